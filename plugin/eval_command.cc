#include <algorithm>
#include <cstdio>
#include <stdexcept>
#include <iostream>

#include "colmap_bridge/errors.h"
#include "colmap_bridge/file_utils.h"
#include "colmap_bridge/mat_io.h"
#include "colmap_bridge/view_selection.h"
#include "colmap_bridge/workspace.h"
#include "colmap_bridge/ply_io.h"
#include "fusion/alignment.h"
#include "fusion/bounding_box.h"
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

namespace {

std::vector<Eigen::Vector3f> ReadPlyPositions(const std::string& path) {
  std::vector<Eigen::Vector3f> xyz;
  for (const auto& p : bridge::ReadPly(path)) xyz.push_back(p.xyz);
  return xyz;
}

}  // namespace

void PointEvalCommandOptions::Check() const {
  bridge::CheckOption(alignment == "none" || alignment == "cameras" || alignment == "cameras_icp",
                      "Eval.alignment must be none, cameras or cameras_icp, got '" + alignment + "'");
  bridge::CheckOption(alignment == "none" || !gt_sparse_path.empty(), "Eval.alignment cameras needs Eval.gt_sparse_path");
  bridge::CheckOption(tau > 0 || tau_rel > 0, "Eval.tau or Eval.tau_rel must be > 0");
}

fusion::PointCloudScores RunEvalPointsImpl(const PointEvalCommandOptions& options) {
  options.Check();
  const bridge::Workspace ws(options.workspace_path);
  std::vector<Eigen::Vector3f> points = ReadPlyPositions(options.input_path);
  const std::vector<Eigen::Vector3f> gt = ReadPlyPositions(options.gt_path);
  if (gt.empty()) bridge::ThrowInputError(options.gt_path, "the GT point cloud is empty");
  fusion::Similarity transform;
  if (options.alignment != "none") {
    const bridge::SparseModel gt_model = bridge::ReadSparseModel(options.gt_sparse_path);
    const fusion::AlignmentResult a = fusion::AlignModelsByCameraCenters(ws.Model(), gt_model);
    std::printf("alignment: %zu cameras, %zu inliers, rms %.6g (GT units), scale %.6g\n", a.num_correspondences,
                a.num_inliers, a.rms_error, a.transform.scale);
    transform = a.transform;
  }
  const double scene_depth = bridge::MedianSceneDepth(ws.Model()) * transform.scale;
  fusion::PointCloudEvalOptions eval;
  eval.tau = options.tau > 0 ? options.tau : options.tau_rel * scene_depth;
  if (options.alignment == "cameras_icp" && eval.tau > 0) {
    transform = fusion::RefineByIcp(points, gt, transform, 5 * eval.tau, eval.tau);
    std::printf("ICP refinement: scale %.6g\n", transform.scale);
  }
  for (auto& p : points) p = transform(p.cast<double>()).cast<float>();
  if (!(eval.tau > 0)) bridge::ThrowInputError(ws.SparseDir(), "no sparse points to derive the scene depth from; pass --Eval.tau");
  eval.outlier_cap = options.outlier_cap > 0 ? std::max(options.outlier_cap, eval.tau) : 10 * eval.tau;
  if (!options.bbox_path.empty()) {
    const fusion::BoundingBox box = fusion::ReadBoundingBox(options.bbox_path);
    eval.use_bbox = true;
    eval.bbox_min = box.min;
    eval.bbox_max = box.max;
  }
  const fusion::PointCloudScores s = fusion::EvaluatePointCloud(points, gt, eval);
  std::printf("points %zu, GT points %zu, scene depth %.6g, tau %.6g (%.3g%% of the scene depth), cap %.6g\n",
              s.num_points, s.num_gt_points, scene_depth, eval.tau, 100 * eval.tau / scene_depth, eval.outlier_cap);
  std::printf("accuracy     mean %.6g  median %.6g\n", s.accuracy_mean, s.accuracy_median);
  std::printf("completeness mean %.6g  median %.6g\n", s.completeness_mean, s.completeness_median);
  std::printf("overall      %.6g\n", s.overall);
  std::printf("precision %.2f%%  recall %.2f%%  F-score %.2f%%\n", 100 * s.precision, 100 * s.recall, 100 * s.fscore);
  return s;
}

int RunEval(int argc, char** argv) {
  std::string workspace_path, gt_path, input_type = "geometric", eval_type = "depth";
  PointEvalCommandOptions points;
  OptionManager manager("eval");
  manager.AddRequiredOption("workspace_path", &workspace_path, "Workspace with depth maps / its sparse model.");
  manager.AddDefaultOption("eval_type", &eval_type, "depth (depth maps vs GT maps) or points (PLY vs GT PLY).");
  manager.AddDefaultOption("gt_path", &gt_path,
                           "depth: GT maps NAME.bin (default WORKSPACE/gt/depth_maps); points: GT PLY "
                           "(default WORKSPACE/gt/points.ply).");
  manager.AddDefaultOption("input_type", &input_type, "depth: geometric or photometric maps.");
  manager.AddDefaultOption("input_path", &points.input_path, "points: the PLY (default WORKSPACE/fused.ply).");
  manager.AddDefaultOption("Eval.tau", &points.tau, "points: F-score threshold in GT units (<= 0: use tau_rel).");
  manager.AddDefaultOption("Eval.tau_rel", &points.tau_rel,
                           "points: threshold as a share of the median scene depth of the sparse points.");
  manager.AddDefaultOption("Eval.outlier_cap", &points.outlier_cap, "points: distance cap (<= 0: 10 x tau).");
  manager.AddDefaultOption("Eval.alignment", &points.alignment,
                           "points: none, cameras (similarity from the workspace's camera centres onto "
                           "Eval.gt_sparse_path's, matched by image name) or cameras_icp (then refined by "
                           "similarity ICP of the cloud onto the GT cloud, as Tanks and Temples).");
  manager.AddDefaultOption("Eval.gt_sparse_path", &points.gt_sparse_path, "points: GT sparse model folder.");
  manager.AddDefaultOption("Eval.bbox_path", &points.bbox_path,
                           "points: file 'min_x min_y min_z max_x max_y max_z' (GT frame).");
  return RunGuarded([&] {
    if (!manager.Parse(argc, argv)) return;
    if (eval_type == "depth") {
      RunEvalDepthImpl(workspace_path,
                       gt_path.empty() ? bridge::JoinPaths(workspace_path, "gt/depth_maps") : gt_path, input_type);
    } else if (eval_type == "points") {
      points.workspace_path = workspace_path;
      if (points.input_path.empty()) points.input_path = bridge::JoinPaths(workspace_path, "fused.ply");
      points.gt_path = gt_path.empty() ? bridge::JoinPaths(workspace_path, "gt/points.ply") : gt_path;
      RunEvalPointsImpl(points);
    } else {
      throw std::invalid_argument("eval_type must be depth or points, got '" + eval_type + "'");
    }
  });
}

}  // namespace wtmvs::plugin
