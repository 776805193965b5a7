#include "model/train/trainer.h"

#include <atomic>
#include <chrono>
#include <cstdio>
#include <numeric>
#include <random>
#include <stdexcept>

#include "colmap_bridge/errors.h"
#include "colmap_bridge/file_utils.h"
#include "model/checkpoint.h"
#include "model/losses.h"
#include "model/runtime.h"
#include "model/train/dataset.h"
#include "model/state_dict_import.h"
#include "model/wtmvsnet.h"
// After the LibTorch headers: the PyPI wheel's c10 (built without glog)
// defines LOG macros of its own that drop INFO; glog's must win.
#include <glog/logging.h>

namespace wtmvs::train {

using bridge::Str;

namespace {

std::atomic<bool> g_stop{false};

std::string CheckpointName(int64_t epoch) {
  char name[32];
  std::snprintf(name, sizeof(name), "model_%06lld.ckpt", static_cast<long long>(epoch));
  return name;
}

// The moving average of a network's weights (TrainOptions::ema_decay), kept
// in a second network of the same options (none when off: no memory, and
// the random initialisation of the trained network's stream is untouched).
class WeightAverage {
 public:
  WeightAverage(const model::WtMvsNetOptions& options, double decay)
      : decay_(decay), net_(decay > 0 ? model::WtMvsNet(options) : model::WtMvsNet(nullptr)) {}

  bool enabled() const { return decay_ > 0; }
  model::WtMvsNet& net() { return net_; }

  // Starts the average at `source`'s weights, or at `resume_path` if given and present.
  void Start(model::WtMvsNet& source, const std::string& resume_path, const torch::Device& device) {
    if (!enabled()) return;
    net_->to(device);
    if (!resume_path.empty() && bridge::FileExists(resume_path)) {
      model::LoadCheckpoint(resume_path, *net_);
      LOG(INFO) << "Weight average resumed from " << resume_path;
      return;
    }
    torch::NoGradGuard no_grad;
    CopyInto(source, /*parameter_weight=*/1.0);
  }

  // ema <- decay * ema + (1 - decay) * source; buffers copied.
  void Update(model::WtMvsNet& source) {
    if (!enabled()) return;
    torch::NoGradGuard no_grad;
    CopyInto(source, 1.0 - decay_);
  }

 private:
  void CopyInto(model::WtMvsNet& source, double parameter_weight) {
    const auto from = source->named_parameters();
    for (auto& item : net_->named_parameters()) {
      torch::Tensor& to = item.value();
      to.mul_(1.0 - parameter_weight).add_(from[item.key()], parameter_weight);
    }
    const auto from_buffers = source->named_buffers();
    for (auto& item : net_->named_buffers()) item.value().copy_(from_buffers[item.key()]);
  }

  double decay_;
  model::WtMvsNet net_;
};

void SaveAll(const std::string& dir, const std::string& name, model::WtMvsNet& net, torch::optim::Adam& adam,
             const TrainOptions& options, const model::TrainingState& state, WeightAverage& average) {
  const std::string path = bridge::JoinPaths(dir, name);
  if (average.enabled()) {
    model::SaveCheckpoint(EmaCheckpointPath(path), *average.net(), options.network, state);
    model::SaveCheckpoint(EmaCheckpointPath(bridge::JoinPaths(dir, "last.ckpt")), *average.net(), options.network,
                          state);
  }
  model::SaveCheckpoint(path, *net, options.network, state);
  model::SaveCheckpoint(bridge::JoinPaths(dir, "last.ckpt"), *net, options.network, state);
  torch::serialize::OutputArchive archive;
  adam.save(archive);
  const std::string optim = bridge::JoinPaths(dir, "last.optim");
  archive.save_to(optim + ".tmp");
  std::rename((optim + ".tmp").c_str(), optim.c_str());
}

}  // namespace

void RequestStop() { g_stop = true; }

std::string EmaCheckpointPath(const std::string& checkpoint_path) {
  const std::string suffix = ".ckpt";
  const bool has_suffix = checkpoint_path.size() >= suffix.size() &&
                          checkpoint_path.compare(checkpoint_path.size() - suffix.size(), suffix.size(), suffix) == 0;
  const std::string stem =
      has_suffix ? checkpoint_path.substr(0, checkpoint_path.size() - suffix.size()) : checkpoint_path;
  return stem + ".ema.ckpt";
}

void TrainOptions::Check() const {
  bridge::CheckOption(!dataset_path.empty(), "dataset_path is required");
  bridge::CheckOption(!output_path.empty(), "output_path is required");
  bridge::CheckOption(num_epochs >= 1, "num_epochs must be >= 1");
  bridge::CheckOption(learning_rate > 0 && lr_gamma > 0, "learning_rate and lr_gamma must be > 0");
  bridge::CheckOption(max_steps_per_epoch >= 0 && log_every >= 1, "max_steps_per_epoch >= 0 and log_every >= 1");
  bridge::CheckOption(init_state_dict.empty() || init_checkpoint.empty(),
                      "set init_state_dict or init_checkpoint, not both");
  bridge::CheckOption(init_checkpoint.empty() || bridge::FileExists(init_checkpoint),
                      Str("init_checkpoint '", init_checkpoint, "' does not exist"));
  bridge::CheckOption(ema_decay >= 0 && ema_decay < 1, "ema_decay must be in [0, 1)");
  data.Check();
  network.Check();
  loss.Check(network.NumStages());
}

double LearningRate(const TrainOptions& options, int64_t epoch) {
  double lr = options.learning_rate;
  for (int m : options.lr_milestones) {
    if (epoch >= m) lr *= options.lr_gamma;
  }
  return lr;
}

TrainSummary Train(const TrainOptions& options, const StepCallback& callback) {
  options.Check();
  g_stop = false;
  // Before the seed, which asks ATen about CUDA: its first answer stays.
  const torch::Device device = model::ResolveDevice(options.device);
  torch::manual_seed(options.seed);
  std::mt19937 rng(static_cast<uint32_t>(options.seed));
  const auto dataset = OpenDataset(options.dataset_type, options.dataset_path, options.data);
  if (dataset->size() == 0) bridge::ThrowInputError(options.dataset_path, "dataset has no samples");
  bridge::CreateDirs(options.output_path);

  model::WtMvsNetOptions network = options.network;
  model::TrainingState state;
  const std::string last = bridge::JoinPaths(options.output_path, "last.ckpt");
  const bool resuming = options.resume && bridge::FileExists(last);
  bool adding_ncc = false;
  if (resuming) {
    network = model::ReadCheckpointInfo(last).options;
  } else if (!options.init_checkpoint.empty()) {
    network = model::ReadCheckpointInfo(options.init_checkpoint).options;
    // Adding the NCC channel to a checkpoint without one (its weights start at 0).
    adding_ncc = network.ncc_window == 0 && options.network.ncc_window > 0;
    if (adding_ncc) network.ncc_window = options.network.ncc_window;
  }
  model::WtMvsNet net(network);
  if (!resuming && !options.init_checkpoint.empty()) {
    model::LoadCheckpoint(options.init_checkpoint, *net, /*grow_input_channels=*/adding_ncc);
    LOG(INFO) << "Fine-tuning from " << options.init_checkpoint;
  }
  if (!options.init_state_dict.empty() && !resuming) {
    const model::ImportReport report = model::ImportStateDict(
        options.init_state_dict, *net, model::KeyMapByName(options.init_key_map), /*strict=*/false);
    LOG(INFO) << "Initialised " << report.loaded.size() << " tensors from " << options.init_state_dict << " ("
              << report.missing.size() << " missing, " << report.unexpected.size() << " unexpected, "
              << report.mismatched.size() << " mis-shaped)";
  }
  net->to(device);
  torch::optim::Adam adam(net->parameters(),
                          torch::optim::AdamOptions(options.learning_rate).weight_decay(options.weight_decay));
  if (resuming) {
    state = model::LoadCheckpoint(last, *net).state;
    const std::string optim = bridge::JoinPaths(options.output_path, "last.optim");
    if (bridge::FileExists(optim)) {
      torch::serialize::InputArchive archive;
      archive.load_from(optim);
      adam.load(archive);
    }
    LOG(INFO) << "Resuming from " << last << " at epoch " << state.epoch << ", step " << state.step;
  }
  TrainOptions effective = options;
  effective.network = network;
  WeightAverage average(network, options.ema_decay);
  average.Start(net, resuming ? EmaCheckpointPath(last) : std::string(), device);

  const size_t steps_per_epoch =
      options.max_steps_per_epoch > 0 ? std::min<size_t>(options.max_steps_per_epoch, dataset->size()) : dataset->size();
  LOG(INFO) << "Training " << model::RegularizerName(network.regularizer) << (network.use_wet ? " + WET" : "")
            << " on " << dataset->size() << " samples (" << steps_per_epoch << " steps per epoch), "
            << options.data.num_views << " views, crop " << options.data.width << "x" << options.data.height;

  TrainSummary summary;
  summary.epochs_done = state.epoch;
  const auto start = std::chrono::steady_clock::now();
  int64_t steps_this_run = 0;
  const int64_t total_steps = (options.num_epochs - state.epoch) * static_cast<int64_t>(steps_per_epoch);
  net->train();
  for (int64_t epoch = state.epoch; epoch < options.num_epochs; ++epoch) {
    const double lr = LearningRate(options, epoch);
    for (auto& group : adam.param_groups()) static_cast<torch::optim::AdamOptions&>(group.options()).lr(lr);
    std::vector<size_t> order(dataset->size());
    std::iota(order.begin(), order.end(), 0);
    std::shuffle(order.begin(), order.end(), rng);
    for (size_t i = 0; i < steps_per_epoch; ++i) {
      const MvsSample s = dataset->Get(order[i], &rng);
      const torch::Tensor images = s.images.unsqueeze(0).to(device), K = s.K.unsqueeze(0).to(device),
                          E = s.E.unsqueeze(0).to(device);
      const torch::Tensor gt = s.depth.unsqueeze(0).to(device);
      adam.zero_grad();
      const model::WtMvsNetOutput out =
          net->forward(images, K, E, torch::tensor({s.depth_min}).to(device), torch::tensor({s.depth_max}).to(device));
      const model::LossTerms loss = model::WtMvsNetLoss(out, gt, K, E, options.loss);
      loss.total.backward();
      adam.step();
      average.Update(net);
      ++state.step;
      ++steps_this_run;

      StepStats stats;
      stats.epoch = epoch;
      stats.step = state.step;
      stats.loss = loss.total.item<double>();
      {
        torch::NoGradGuard no_grad;
        const torch::Tensor ref_gt = gt.select(1, 0);
        const torch::Tensor valid = ref_gt > 0;
        const torch::Tensor err = (out.depth - ref_gt).abs().masked_select(valid);
        if (err.numel() > 0) {
          stats.abs_error = err.mean().item<double>();
          stats.within_1pct =
              (err < 0.01 * (s.depth_max - s.depth_min)).to(torch::kFloat32).mean().item<double>();
        }
      }
      if (steps_this_run == 1) summary.first_loss = stats.loss;
      summary.last_loss = stats.loss;
      if (state.step % options.log_every == 0 || i + 1 == steps_per_epoch) {
        const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        const double eta = elapsed / steps_this_run * (total_steps - steps_this_run);
        LOG(INFO) << "epoch " << epoch + 1 << "/" << options.num_epochs << " step " << i + 1 << "/"
                  << steps_per_epoch << " loss " << stats.loss << " abs err " << stats.abs_error
                  << " <1% " << 100 * stats.within_1pct << "% lr " << lr << " " << elapsed / steps_this_run
                  << " s/step ETA " << static_cast<int64_t>(eta) << " s";
      }
      const bool keep_going = !callback || callback(stats);
      if (!keep_going || g_stop) {
        SaveAll(options.output_path, "interrupted.ckpt", net, adam, effective, state, average);
        summary.interrupted = true;
        summary.steps_done = state.step;
        summary.last_checkpoint = last;
        LOG(WARNING) << "Stopped at epoch " << epoch + 1 << ", step " << state.step << "; saved " << last;
        return summary;
      }
    }
    state.epoch = epoch + 1;
    SaveAll(options.output_path, CheckpointName(state.epoch), net, adam, effective, state, average);
    summary.epochs_done = state.epoch;
    summary.last_checkpoint = bridge::JoinPaths(options.output_path, CheckpointName(state.epoch));
  }
  summary.steps_done = state.step;
  return summary;
}

}  // namespace wtmvs::train
