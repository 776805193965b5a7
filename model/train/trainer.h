// The training loop: Adam, a step learning-rate schedule, per-epoch and
// on-signal checkpoints, --resume, progress with loss, depth error and ETA.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "model/train/train_options.h"

namespace wtmvs::train {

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
