// The training loop: Adam, a step learning-rate schedule, per-epoch and
// on-signal checkpoints, --resume, progress with loss, depth error and ETA.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "model/train/dataset.h"
#include "model/wtmvsnet_options.h"

namespace wtmvs::train {

struct TrainOptions {
  std::string dataset_type = "blendedmvs";
  std::string dataset_path;
  std::string output_path;  // checkpoints: OUTPUT/model_{epoch:06d}.ckpt and OUTPUT/last.ckpt
  DatasetOptions data;
  model::WtMvsNetOptions network = model::WtMvsNetOptions::Paper();
  model::LossOptions loss;
  int num_epochs = 16;
  double learning_rate = 1e-3;
  std::vector<int> lr_milestones = {6, 8, 12};  // epochs after which lr *= lr_gamma
  double lr_gamma = 0.5;
  double weight_decay = 0.0;
  // Steps per epoch (0 = the whole dataset).
  int max_steps_per_epoch = 0;
  uint64_t seed = 0;
  // Continue from OUTPUT/last.ckpt (weights, optimizer, epoch).
  bool resume = false;
  // Log a progress line every this many steps.
  int log_every = 10;
  // "cpu", "cuda", "cuda:N" (see model::ConfigureRuntime).
  std::string device = "cpu";
  // Optional initial weights: a PyTorch state dict and its key map
  // ("identity", "transmvsnet"); keys that do not fit are skipped and logged.
  std::string init_state_dict;
  std::string init_key_map = "identity";

  void Check() const;  // throws std::invalid_argument
};

struct StepStats {
  double loss = 0;
  double abs_error = 0;       // mean |depth - gt| over valid pixels, final stage
  double within_1pct = 0;     // fraction within 1 % of the depth range
  int64_t epoch = 0, step = 0;
};

struct TrainSummary {
  int64_t epochs_done = 0;
  int64_t steps_done = 0;
  double first_loss = 0;
  double last_loss = 0;
  bool interrupted = false;
  std::string last_checkpoint;
};

// Called after every step; return false to stop (a checkpoint is written).
using StepCallback = std::function<bool(const StepStats&)>;

TrainSummary Train(const TrainOptions& options, const StepCallback& callback = {});

// Asks a running Train() to checkpoint and return (async-signal-safe; the
// train command installs it for SIGINT and SIGTERM).
void RequestStop();

// Learning rate of an epoch: learning_rate * gamma^(milestones passed).
double LearningRate(const TrainOptions& options, int64_t epoch);

}  // namespace wtmvs::train
