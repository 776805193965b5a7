#include <csignal>
#include <sstream>

#include "model/runtime.h"
#include "model/train/trainer.h"
// After the LibTorch headers: the PyPI wheel's c10 (built without glog)
// defines LOG macros of its own that drop INFO; glog's must win.
#include <glog/logging.h>

#include "plugin/command_util.h"
#include "plugin/commands.h"
#include "plugin/option_manager.h"

namespace wtmvs::plugin {

namespace {

void OnSignal(int) { train::RequestStop(); }

std::vector<int> ParseIntList(const std::string& text, const char* option) {
  std::vector<int> values;
  std::stringstream s(text);
  std::string item;
  while (std::getline(s, item, ',')) {
    try {
      values.push_back(std::stoi(item));
    } catch (const std::logic_error&) {
      throw std::invalid_argument(std::string(option) + ": invalid integer '" + item + "'");
    }
  }
  return values;
}

}  // namespace

void RunTrainImpl(const train::TrainOptions& options) {
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  const train::TrainSummary summary = train::Train(options);
  LOG(INFO) << (summary.interrupted ? "Interrupted" : "Finished") << " after " << summary.epochs_done
            << " epochs, " << summary.steps_done << " steps; loss " << summary.first_loss << " -> "
            << summary.last_loss << "; checkpoint " << summary.last_checkpoint;
}

int RunTrain(int argc, char** argv) {
  train::TrainOptions options;
  model::RuntimeOptions runtime;
  std::string preset = "paper", regularizer = "ct", milestones = "6,8,12", pixel_set = "union";
  bool use_wet = true;
  OptionManager manager("train");
  manager.AddRequiredOption("dataset_path", &options.dataset_path, "Training data root.");
  manager.AddDefaultOption("dataset_type", &options.dataset_type, "blendedmvs or dtu (MVSNet layouts).");
  manager.AddRequiredOption("output_path", &options.output_path, "Checkpoint folder.");
  manager.AddDefaultOption("resume", &options.resume, "Continue from OUTPUT/last.ckpt.");
  manager.AddDefaultOption("init_state_dict", &options.init_state_dict, "PyTorch state dict to start from.");
  manager.AddDefaultOption("init_key_map", &options.init_key_map, "Key map of init_state_dict: identity, transmvsnet.");
  manager.AddDefaultOption("init_checkpoint", &options.init_checkpoint,
                           "colmap-wtmvs checkpoint to fine-tune from (its options and weights; epoch 0).");
  manager.AddDefaultOption("WTMVS.preset", &preset, "Network preset: paper or tiny.");
  manager.AddDefaultOption("WTMVS.regularizer", &regularizer, "ct (Cost Transformer) or cnn3d.");
  manager.AddDefaultOption("WTMVS.use_wet", &use_wet, "Window-based Epipolar Transformer on/off.");
  int ncc_window = 0;
  manager.AddDefaultOption("WTMVS.ncc_window", &ncc_window,
                           "NCC cost channel over NxN patches (0: off; odd >= 3). With --init_checkpoint "
                           "of a model without one: added, its weights starting at 0.");
  manager.AddDefaultOption("WTMVS.num_threads", &runtime.num_threads, "CPU threads (<= 0: all).");
  manager.AddDefaultOption("WTMVS.device", &runtime.device, "cpu, cuda or cuda:N.");
  manager.AddDefaultOption("WTMVS.precision", &runtime.precision,
                           "Transformer matmuls: fp32, bf16, or auto (bf16 where the CPU has AMX or AVX512-BF16).");
  manager.AddDefaultOption("WTMVS.gemm_backend", &runtime.gemm_backend,
                           "Float32 matrix products: blas (LibTorch's BLAS, MKL), onednn, or auto (onednn on a non-Intel CPU "
                           "with AVX-512, where MKL runs AVX2 code; blas otherwise).");
  manager.AddDefaultOption("Train.num_epochs", &options.num_epochs, "Epochs.");
  manager.AddDefaultOption("Train.learning_rate", &options.learning_rate, "Adam learning rate.");
  manager.AddDefaultOption("Train.lr_milestones", &milestones, "Epochs after which lr *= lr_gamma.");
  manager.AddDefaultOption("Train.lr_gamma", &options.lr_gamma, "Learning-rate factor at each milestone.");
  manager.AddDefaultOption("Train.weight_decay", &options.weight_decay, "Adam weight decay.");
  manager.AddDefaultOption("Train.max_steps_per_epoch", &options.max_steps_per_epoch, "0: the whole dataset.");
  manager.AddDefaultOption("Train.log_every", &options.log_every, "Progress line every N steps.");
  manager.AddDefaultOption("Train.num_views", &options.data.num_views, "Views per sample (reference + sources).");
  manager.AddDefaultOption("Train.height", &options.data.height, "Crop height (<= 0: full image).");
  manager.AddDefaultOption("Train.width", &options.data.width, "Crop width (<= 0: full image).");
  manager.AddDefaultOption("Train.random_crop", &options.data.random_crop, "Random crop position.");
  manager.AddDefaultOption("Train.lighting", &options.data.lighting, "DTU lighting 0-6, -1 random.");
  manager.AddDefaultOption("Train.source_pool", &options.data.source_pool,
                           "Draw the num_views - 1 sources at random from pair.txt's best source_pool "
                           "(0: always the best ones).");
  manager.AddDefaultOption("Train.min_num_views", &options.data.min_num_views,
                           "> 0: views per sample drawn in [min_num_views, num_views] (e.g. 2, for two-view "
                           "pairs); 0: always num_views.");
  manager.AddDefaultOption("Train.ema_decay", &options.ema_decay,
                           "Moving average of the weights, written beside each checkpoint as *.ema.ckpt "
                           "(0: off; e.g. 0.995).");
  int seed = 0;
  manager.AddDefaultOption("Train.seed", &seed, "Random seed (weights, order, crops).");
  manager.AddDefaultOption("Loss.ce_weight", &options.loss.ce_weight, "lambda_1 of the CE loss.");
  manager.AddDefaultOption("Loss.geo_weight", &options.loss.geo_weight, "lambda_2 of the Geo loss (0: off).");
  manager.AddDefaultOption("Loss.geo_gamma", &options.loss.geo_gamma, "gamma of the Geo loss.");
  manager.AddDefaultOption("Loss.geo_pixel_set", &pixel_set, "union (as the paper writes) or intersection.");
  return RunGuarded([&] {
    if (!manager.Parse(argc, argv)) return;
    options.network = model::WtMvsNetOptions::Preset(preset);
    options.network.regularizer = model::ParseRegularizer(regularizer);
    options.network.use_wet = use_wet;
    options.network.ncc_window = ncc_window;
    options.lr_milestones = ParseIntList(milestones, "Train.lr_milestones");
    if (pixel_set != "union" && pixel_set != "intersection") {
      throw std::invalid_argument("Loss.geo_pixel_set must be union or intersection");
    }
    options.loss.geo_pixel_set =
        pixel_set == "union" ? model::GeoPixelSet::kUnion : model::GeoPixelSet::kIntersection;
    options.seed = static_cast<uint64_t>(seed);
    options.device = runtime.device;
    model::ConfigureRuntime(runtime);
    LOG(INFO) << model::DescribeRuntime();
    RunTrainImpl(options);
  });
}

}  // namespace wtmvs::plugin
