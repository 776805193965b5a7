#include <cstdio>
#include <iostream>

#include "colmap_bridge/errors.h"
#include "colmap_bridge/file_utils.h"
#include "colmap_bridge/mat_io.h"
#include "colmap_bridge/view_selection.h"
#include "colmap_bridge/workspace.h"
#include "fusion/depth_evaluation.h"
#include "plugin/command_util.h"
#include "plugin/commands.h"
#include "plugin/option_manager.h"

namespace wtmvs::plugin {

fusion::DepthErrors RunEvalDepthImpl(const std::string& workspace_path, const std::string& gt_path,
                                     const std::string& input_type) {
  const bridge::Workspace ws(workspace_path);
  const bridge::InputType type = bridge::ParseInputType(input_type);
  const auto ranges = bridge::ComputeDepthRanges(ws.Model(), bridge::DepthRangeOptions(), ws.SparseDir());
  std::vector<fusion::DepthErrors> all;
  std::printf("%-28s %9s %9s %9s %8s %8s %8s\n", "image", "coverage", "abs_rel", "mae/rng", "<0.5%", "<1%", "<2%");
  auto row = [](const std::string& name, const fusion::DepthErrors& e) {
    std::printf("%-28s %8.1f%% %9.5f %9.5f %7.1f%% %7.1f%% %7.1f%%\n", name.c_str(), 100 * e.coverage, e.abs_rel,
                e.mae_over_range, 100 * e.within_05, 100 * e.within_1, 100 * e.within_2);
  };
  for (const auto& [id, image] : ws.Model().images) {
    const std::string est_path = ws.DepthMapPath(image.name, type);
    const std::string gt_file = bridge::JoinPaths(gt_path, image.name + ".bin");
    if (!bridge::FileExists(est_path)) continue;
    const fusion::DepthErrors e =
        fusion::CompareDepth(bridge::ReadMat(est_path, bridge::MapKind::kDepth),
                             bridge::ReadMat(gt_file, bridge::MapKind::kDepth), ranges.at(id).min, ranges.at(id).max);
    row(image.name, e);
    all.push_back(e);
  }
  if (all.empty()) bridge::ThrowInputError(ws.StereoDir(), std::string("no ") + input_type + " depth maps to evaluate");
  const fusion::DepthErrors mean = fusion::MeanErrors(all);
  row("mean", mean);
  return mean;
}

int RunEval(int argc, char** argv) {
  std::string workspace_path, gt_path, input_type = "geometric";
  OptionManager manager("eval");
  manager.AddRequiredOption("workspace_path", &workspace_path, "Workspace with depth maps.");
  manager.AddDefaultOption("gt_path", &gt_path, "GT depth maps NAME.bin (default WORKSPACE/gt/depth_maps).");
  manager.AddDefaultOption("input_type", &input_type, "geometric or photometric maps.");
  return RunGuarded([&] {
    if (!manager.Parse(argc, argv)) return;
    RunEvalDepthImpl(workspace_path, gt_path.empty() ? bridge::JoinPaths(workspace_path, "gt/depth_maps") : gt_path,
                     input_type);
  });
}

}  // namespace wtmvs::plugin
