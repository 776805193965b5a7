#include <algorithm>
#include <cmath>
#include <cstdio>

#include "colmap_bridge/errors.h"
#include "colmap_bridge/file_utils.h"
#include "colmap_bridge/mat_io.h"
#include "colmap_bridge/math_utils.h"
#include "colmap_bridge/view_selection.h"
#include "colmap_bridge/workspace.h"
#include "fusion/depth_evaluation.h"
#include "plugin/command_util.h"
#include "plugin/commands.h"
#include "plugin/option_manager.h"

namespace wtmvs::plugin {

namespace {

double Coverage(const bridge::Mat& m) {
  size_t valid = 0;
  for (size_t i = 0; i < static_cast<size_t>(m.width) * m.height; ++i) valid += m.data[i] > 0;
  return static_cast<double>(valid) / (static_cast<double>(m.width) * m.height);
}

// Agreement at `ours`' pixel centres, `other` sampled at the nearest pixel
// after scaling by the size ratio (the stereo_fusion convention).
void Agreement(const bridge::Mat& ours, const bridge::Mat& other, CompareRow* row) {
  std::vector<double> rel;
  for (int r = 0; r < ours.height; ++r) {
    for (int c = 0; c < ours.width; ++c) {
      const float d = ours.At(r, c);
      const float o = fusion::SampleScaled(other, ours.width, ours.height, r, c);
      if (d > 0 && o > 0) rel.push_back(std::abs(d - o) / o);
    }
  }
  if (rel.empty()) return;
  row->agreement = static_cast<double>(std::count_if(rel.begin(), rel.end(), [](double x) { return x <= 0.01; })) /
                   rel.size();
  row->median_rel_diff = bridge::Median(std::move(rel));
}

}  // namespace

std::vector<CompareRow> RunCompareImpl(const std::string& workspace_path, const std::string& other_path,
                                       const std::string& input_type, const std::string& gt_path) {
  const bridge::Workspace ours(workspace_path), other(other_path);
  const bridge::InputType type = bridge::ParseInputType(input_type);
  const auto ranges = bridge::ComputeDepthRanges(ours.Model(), bridge::DepthRangeOptions(), ours.SparseDir());
  std::vector<CompareRow> rows;
  std::printf("%-24s %8s %8s %9s %9s", "image", "ours", "other", "agree<1%", "med_rel");
  if (!gt_path.empty()) std::printf(" %9s %9s %9s %9s", "ours<1%", "other<1%", "ours_cov", "other_cov");
  std::printf("\n");
  for (const auto& [id, image] : ours.Model().images) {
    const std::string a = ours.DepthMapPath(image.name, type), b = other.DepthMapPath(image.name, type);
    if (!bridge::FileExists(a) || !bridge::FileExists(b)) continue;
    const bridge::Mat da = bridge::ReadMat(a, bridge::MapKind::kDepth), db = bridge::ReadMat(b, bridge::MapKind::kDepth);
    CompareRow row;
    row.name = image.name;
    row.coverage = Coverage(da);
    row.other_coverage = Coverage(db);
    Agreement(da, db, &row);
    std::printf("%-24s %7.1f%% %7.1f%% %8.1f%% %9.5f", row.name.c_str(), 100 * row.coverage, 100 * row.other_coverage,
                100 * row.agreement, row.median_rel_diff);
    const std::string gt_file = gt_path.empty() ? "" : bridge::JoinPaths(gt_path, image.name + ".bin");
    if (!gt_file.empty() && bridge::FileExists(gt_file)) {
      const bridge::Mat gt = bridge::ReadMat(gt_file, bridge::MapKind::kDepth);
      const bridge::DepthRange& range = ranges.at(id);
      row.has_gt = true;
      row.ours = fusion::CompareDepth(da, gt, range.min, range.max);
      row.other = fusion::CompareDepth(db, gt, range.min, range.max);
      std::printf(" %8.1f%% %8.1f%% %8.1f%% %8.1f%%", 100 * row.ours.within_1, 100 * row.other.within_1,
                  100 * row.ours.coverage, 100 * row.other.coverage);
    }
    std::printf("\n");
    rows.push_back(row);
  }
  if (rows.empty()) {
    bridge::ThrowInputError(other.StereoDir(), "no image has " + input_type + " depth maps in both workspaces");
  }
  return rows;
}

int RunCompare(int argc, char** argv) {
  std::string workspace_path, other_path, input_type = "geometric", gt_path;
  OptionManager manager("compare");
  manager.AddRequiredOption("workspace_path", &workspace_path, "Our workspace.");
  manager.AddRequiredOption("other_path", &other_path, "The other workspace (same images, e.g. PatchMatchStereo).");
  manager.AddDefaultOption("input_type", &input_type, "geometric or photometric maps.");
  manager.AddDefaultOption("gt_path", &gt_path, "Optional GT depth maps NAME.bin: scores both.");
  return RunGuarded([&] {
    if (!manager.Parse(argc, argv)) return;
    RunCompareImpl(workspace_path, other_path, input_type, gt_path);
  });
}

}  // namespace wtmvs::plugin
