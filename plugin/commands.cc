#include "plugin/commands.h"

#include <iostream>

#include "model/runtime.h"

namespace wtmvs::plugin {

const std::vector<Command>& Commands() {
  static const std::vector<Command> commands = {
      {"help", RunHelp, "List the commands."},
      {"version", RunVersion, "Print the version and the LibTorch runtime."},
      {"synth", RunSynth, "Write a synthetic dense workspace with exact ground truth."},
      {"model_converter", RunModelConverter, "Convert a sparse model between BIN and TXT."},
      {"view_selection", RunViewSelection,
       "Validate a workspace; print source views and depth ranges (optionally as pair.txt)."},
      {"dense", RunDense,
       "WT-MVSNet depth/normal/confidence maps for a workspace (replaces patch_match_stereo)."},
      {"fusion", RunFusion, "Built-in fusion of the depth and normal maps into fused.ply (+ .vis)."},
      {"eval", RunEval, "Depth maps or a point cloud against ground truth (accuracy, completeness, F-score)."},
      {"compare", RunCompare, "Our depth maps against another workspace's (e.g. PatchMatchStereo)."},
      {"pipeline", RunPipeline, "Images to fused point cloud: COLMAP SfM (CPU), undistortion, dense, fusion."},
      {"train", RunTrain, "Train WT-MVSNet on a BlendedMVS- or DTU-layout dataset."},
  };
  return commands;
}

int RunHelp(int, char**) {
  std::cout << "colmap-wtmvs: WT-MVSNet dense stereo for COLMAP workspaces.\n\n"
            << "Usage: colmap-wtmvs COMMAND [options]   (colmap-wtmvs COMMAND --help)\n\n"
            << "Commands:\n";
  for (const auto& command : Commands()) {
    std::cout << "  " << command.name << std::string(18 - std::string(command.name).size(), ' ')
              << command.summary << "\n";
  }
  return 0;
}

int RunVersion(int, char**) {
  std::cout << "colmap-wtmvs 0.1.0\n" << model::DescribeRuntime() << "\n";
  return 0;
}

}  // namespace wtmvs::plugin
