#include "colmap_bridge/file_utils.h"
#include "fusion/builtin_fusion.h"
#include "plugin/command_util.h"
#include "plugin/commands.h"
#include "plugin/fusion_options.h"
#include "plugin/option_manager.h"

namespace wtmvs::plugin {

int RunFusion(int argc, char** argv) {
  std::string workspace_path, output_path;
  fusion::BuiltinFusionOptions options;
  FusionOptionArgs args;
  OptionManager manager("fusion");
  manager.AddRequiredOption("workspace_path", &workspace_path, "Workspace with depth and normal maps.");
  manager.AddDefaultOption("output_path", &output_path, "Output PLY (default WORKSPACE/fused.ply; + .vis).");
  manager.AddDefaultOption("input_type", &options.input_type, "geometric or photometric maps.");
  AddFusionOptions(&manager, &args, /*builtin_only=*/true);
  return RunGuarded([&] {
    if (!manager.Parse(argc, argv)) return;
    fusion::StereoFusionRunnerOptions unused_colmap;
    std::vector<std::pair<std::string, std::string>> unused_poisson;
    FinishFusionOptions(args, &unused_colmap, &options, &unused_poisson);
    const std::string output = output_path.empty() ? bridge::JoinPaths(workspace_path, "fused.ply") : output_path;
    const fusion::BuiltinFusionResult result = fusion::RunBuiltinFusion(workspace_path, output, options);
    std::printf("Number of fused points: %zu\n", result.num_points);
  });
}

}  // namespace wtmvs::plugin
