#include <iomanip>
#include <iostream>

#include <glog/logging.h>

#include "colmap_bridge/file_utils.h"
#include "colmap_bridge/mvs_camera.h"
#include "colmap_bridge/workspace.h"
#include "plugin/command_util.h"
#include "plugin/commands.h"
#include "plugin/option_manager.h"
#include "plugin/view_options.h"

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
  ViewOptionArgs view_args;
  OptionManager manager("view_selection");
  manager.AddRequiredOption("workspace_path", &options.workspace_path,
                            "Undistorted dense workspace (images/, sparse/, stereo/).");
  manager.AddDefaultOption("output_path", &options.output_path,
                           "Optional MVSNet pair.txt to write (0-based indices in model order).");
  AddViewOptions(&manager, &view_args);
  return RunGuarded([&] {
    if (!manager.Parse(argc, argv)) return;
    FinishViewOptions(&view_args);
    options.views = view_args.views;
    options.depth = view_args.depth;
    options.use_patch_match_cfg = view_args.use_patch_match_cfg;
    RunViewSelectionImpl(options);
  });
}

}  // namespace wtmvs::plugin
