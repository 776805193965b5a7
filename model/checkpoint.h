// Our checkpoint format: one torch pickle (zip) file holding a flat
// dict<string, Tensor> that LibTorch 1.13+ and Python's torch.load both read:
//   "meta.format"   uint8 bytes "colmap-wtmvs-checkpoint-1"
//   "meta.options"  uint8 bytes of WtMvsNetOptions::Serialize()
//   "state.epoch", "state.step"   int64 scalars
//   "model.<name>"  every parameter and buffer, by its registered name
// Written atomically. Weights may be stored in half precision.
#pragma once

#include <string>

#include <torch/torch.h>

#include "model/wtmvsnet_options.h"

namespace wtmvs::model {

struct TrainingState {
  int64_t epoch = 0;
  int64_t step = 0;
};

struct CheckpointInfo {
  WtMvsNetOptions options;
  TrainingState state;
};

void SaveCheckpoint(const std::string& path, torch::nn::Module& module, const WtMvsNetOptions& options,
                    const TrainingState& state = {}, bool half_precision = false);

// Reads only the options and state.
CheckpointInfo ReadCheckpointInfo(const std::string& path);

// Copies the weights into `module` (float32 on the module's device). Throws
// bridge::InputError naming the file and the key for missing, unexpected or
// mis-shaped entries. With grow_input_channels, a weight that is smaller
// than the network's along dimension 1 only (an input channel the network
// has and the file's lacks, e.g. the NCC channel) fills the leading channels
// and the rest become 0, so the network computes what the file's did.
CheckpointInfo LoadCheckpoint(const std::string& path, torch::nn::Module& module, bool grow_input_channels = false);

}  // namespace wtmvs::model
