#include <iomanip>
#include <iostream>

#include <glog/logging.h>

#include "colmap_bridge/file_utils.h"
#include "colmap_bridge/mvs_camera.h"
#include "colmap_bridge/workspace.h"
#include "plugin/command_util.h"
#include "plugin/commands.h"
#include "plugin/option_manager.h"

namespace wtmvs::plugin {

std::vector<bridge::SourceViews> RunViewSelectionImpl(const ViewSelectionCommandOptions& options) {
  options.views.Check();
  options.depth.Check();
  const bridge::Workspace workspace(options.workspace_path);
  const bridge::SparseModel& model = workspace.Model();
  workspace.CheckImagesExist();
  for (const auto& [id, image] : model.images) {
    bridge::MakeMvsCamera(model.cameras.at(image.camera_id), image, workspace.SparseDir());
  }
  if (bridge::FileExists(workspace.FusionConfigPath())) workspace.ReadCheckedFusionConfig();

  std::vector<bridge::PatchMatchProblemSpec> specs;
  const bool use_cfg =
      options.use_patch_match_cfg && bridge::FileExists(workspace.PatchMatchConfigPath());
  if (use_cfg) specs = bridge::ReadPatchMatchConfig(workspace.PatchMatchConfigPath());
  const std::vector<bridge::SourceViews> views = bridge::SelectSourceViews(
      model, options.views, use_cfg ? &specs : nullptr, workspace.PatchMatchConfigPath());
  const auto ranges = bridge::ComputeDepthRanges(model, options.depth, workspace.SparseDir());

  std::cout << "Workspace " << options.workspace_path << ": " << model.images.size()
            << " images, " << model.points3D.size() << " sparse points, " << views.size()
            << " reference images" << (use_cfg ? " (from patch-match.cfg)" : "") << "\n";
  for (const auto& v : views) {
    const auto& range = ranges.at(v.ref_id);
    std::cout << std::left << std::setw(24) << model.images.at(v.ref_id).name << " depth ["
              << std::setprecision(5) << range.min << ", " << range.max << "] (" << range.origin
              << ") sources:";
    for (size_t i = 0; i < v.src_ids.size(); ++i) {
      std::cout << " " << model.images.at(v.src_ids[i]).name << " (" << std::setprecision(4)
                << v.scores[i] << ")";
    }
    std::cout << "\n";
  }
  if (!options.output_path.empty()) {
    bridge::WritePairFile(options.output_path, model, views);
    LOG(INFO) << "Wrote " << options.output_path;
  }
  return views;
}

int RunViewSelection(int argc, char** argv) {
  ViewSelectionCommandOptions options;
  std::string view_rule = "colmap", depth_rule = "colmap";
  OptionManager manager("view_selection");
  manager.AddRequiredOption("workspace_path", &options.workspace_path,
                            "Undistorted dense workspace (images/, sparse/, stereo/).");
  manager.AddDefaultOption("output_path", &options.output_path,
                           "Optional MVSNet pair.txt to write (0-based indices in model order).");
  manager.AddDefaultOption("WTMVS.use_patch_match_cfg", &options.use_patch_match_cfg,
                           "Take reference images and explicit source lists from "
                           "stereo/patch-match.cfg when it exists.");
  manager.AddDefaultOption("WTMVS.view_selection", &view_rule,
                           "Source-view rule: colmap (shared points, 75th-percentile angle) or "
                           "mvsnet (pair.txt score).");
  manager.AddDefaultOption("WTMVS.num_src_images", &options.views.num_src_images,
                           "Source images per reference image.");
  manager.AddDefaultOption("WTMVS.min_triangulation_angle", &options.views.min_triangulation_angle,
                           "colmap rule: minimum 75th-percentile triangulation angle (degrees).");
  manager.AddDefaultOption("WTMVS.depth_range_rule", &depth_rule,
                           "Depth range rule: colmap (1%/99% x0.75/x1.25) or mvsnet "
                           "(3%/10% trimmed means).");
  manager.AddDefaultOption("WTMVS.depth_min", &options.depth.depth_min,
                           "Override of the minimum depth for every image (<= 0: from sparse).");
  manager.AddDefaultOption("WTMVS.depth_max", &options.depth.depth_max,
                           "Override of the maximum depth for every image (<= 0: from sparse).");
  manager.AddDefaultOption("WTMVS.depth_range_min_num_points", &options.depth.min_num_points,
                           "Fewer sparse points per image trigger the documented fallback.");
  return RunGuarded([&] {
    if (!manager.Parse(argc, argv)) return;
    options.views.rule = bridge::ParseViewSelectionRule(view_rule);
    options.depth.rule = bridge::ParseDepthRangeRule(depth_rule);
    RunViewSelectionImpl(options);
  });
}

}  // namespace wtmvs::plugin
