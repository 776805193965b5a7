// The --WTMVS.* options of source-view selection and depth ranges, shared by
// every command that picks views (view_selection, dense).
#pragma once

#include <string>

#include "colmap_bridge/view_selection.h"
#include "plugin/option_manager.h"

namespace wtmvs::plugin {

struct ViewOptionArgs {
  bridge::ViewSelectionOptions views;
  bridge::DepthRangeOptions depth;
  bool use_patch_match_cfg = true;
  std::string view_rule = "colmap";
  std::string depth_rule = "colmap";
};

// Registers the options, bound to `args`.
void AddViewOptions(OptionManager* manager, ViewOptionArgs* args);

// After parsing: turns the rule names into enums (throws std::invalid_argument).
void FinishViewOptions(ViewOptionArgs* args);

}  // namespace wtmvs::plugin
