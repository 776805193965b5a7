// The fusion and meshing options shared by `dense`, `fusion` and `pipeline`:
// --StereoFusion.NAME (passed to colmap stereo_fusion, and read by the
// built-in fusion with the same meaning), --WTMVS.fusion_mode (built-in
// only), --PoissonMeshing.NAME (passed to colmap poisson_mesher).
#pragma once

#include <map>
#include <string>
#include <utility>
#include <vector>

#include "fusion/builtin_fusion.h"
#include "fusion/stereo_fusion_runner.h"
#include "plugin/option_manager.h"

namespace wtmvs::plugin {

struct FusionOptionArgs {
  std::map<std::string, std::string> stereo_fusion;  // "" = the preset's
  std::map<std::string, std::string> poisson;        // "" = COLMAP's default
  // "dense" (max_traversal_depth 2, min_num_pixels 2: a point per pixel
  // group, not per 2-pixel neighbourhood in every view; docs/benchmarks.md)
  // or "colmap" (COLMAP's own defaults). Explicit --StereoFusion.* win.
  std::string preset = "dense";
  int min_num_pixels = -1;  // -1: the preset's (dense 2, colmap 5)
  std::string mode = "standard";
};

// builtin_only (the `fusion` command): without the options only colmap reads
// (colmap-only --StereoFusion.*, --PoissonMeshing.*).
void AddFusionOptions(OptionManager* manager, FusionOptionArgs* args, bool builtin_only = false);

// After parsing: fills both fusions' options (throws std::invalid_argument
// for a value the built-in fusion cannot read) and the poisson pass-through.
void FinishFusionOptions(const FusionOptionArgs& args, fusion::StereoFusionRunnerOptions* colmap,
                         fusion::BuiltinFusionOptions* builtin,
                         std::vector<std::pair<std::string, std::string>>* poisson);

}  // namespace wtmvs::plugin
