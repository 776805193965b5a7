// Where the shipped default weights are (model/weights/wtmvsnet_synth.ckpt,
// see docs/model-card.md). Without LibTorch.
#pragma once

#include <string>

namespace wtmvs::model {

// The shipped checkpoint: the installed copy (PREFIX/share/colmap-wtmvs/)
// next to the executable's prefix, else the source tree's copy. Throws
// bridge::InputError listing the places searched when neither exists.
std::string DefaultCheckpointPath();

// `checkpoint` if not empty, else DefaultCheckpointPath().
std::string ResolveCheckpoint(const std::string& checkpoint);

}  // namespace wtmvs::model
