// The options of `dense` (everything but --workspace_path), shared with
// `pipeline`.
#pragma once

#include <string>

#include "model/dense_options.h"
#include "plugin/fusion_options.h"
#include "plugin/option_manager.h"
#include "plugin/view_options.h"

namespace wtmvs::plugin {

struct DenseOptionArgs {
  model::DenseOptions options;
  ViewOptionArgs views;
  FusionOptionArgs fusion;
  std::string image_names;  // comma-separated
};

void AddDenseOptions(OptionManager* manager, DenseOptionArgs* args);
// After parsing: fills args->options (throws std::invalid_argument).
void FinishDenseOptions(DenseOptionArgs* args);

}  // namespace wtmvs::plugin
