// Source-view selection and per-image depth ranges from the sparse model.
//
// Source views, two rules:
//  - kColmap (PatchMatchStereo's "__auto__"): candidates share sparse points
//    with the reference and the 75th percentile of their triangulation angles
//    is >= min_triangulation_angle; ranked by the number of shared points.
//  - kMvsnet (colmap2mvsnet's pair.txt score): each shared point adds
//    exp(-(theta - theta0)^2 / (2 sigma^2)), sigma = sigma1 below theta0 and
//    sigma2 above; ranked by the score.
// The top num_src_images are kept. Explicit lists and "__all__" in
// patch-match.cfg are honoured as written; "__auto__, N" uses the rule above
// with num_src_images (the N there is PatchMatch's count, 20 by default).
//
// Depth ranges, two rules on the camera-z of the image's track points:
//  - kColmap: z at the 1st / 99th percentile, widened by x0.75 / x1.25.
//  - kMvsnet: mean of the lowest 3 % (>= 1 point) / highest 10 % (>= 5 points).
// Fallback for images with fewer than min_num_points track points: all sparse
// points inside the image's frustum; failing that, the median range of the
// other images. Both are logged as warnings. With no sparse point at all the
// result is an error asking for depth_min / depth_max.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "colmap_bridge/sparse_model.h"
#include "colmap_bridge/workspace.h"

namespace wtmvs::bridge {

enum class ViewSelectionRule { kColmap, kMvsnet };
enum class DepthRangeRule { kColmap, kMvsnet };

// "colmap" | "mvsnet"; throw std::invalid_argument otherwise.
ViewSelectionRule ParseViewSelectionRule(const std::string& name);
DepthRangeRule ParseDepthRangeRule(const std::string& name);

struct ViewSelectionOptions {
  ViewSelectionRule rule = ViewSelectionRule::kColmap;
  // Number of source images per reference image (6 since 2026-12-22, 4
  // before: docs/model-card.md "Six sources with four in the photometric
  // sweeps").
  int num_src_images = 6;
  // kColmap: minimum 75th-percentile triangulation angle, degrees.
  double min_triangulation_angle = 1.0;
  // kMvsnet: score parameters, degrees.
  double mvsnet_theta0 = 5.0;
  double mvsnet_sigma1 = 1.0;
  double mvsnet_sigma2 = 10.0;

  // Throws std::invalid_argument naming the offending option.
  void Check() const;
};

struct DepthRangeOptions {
  DepthRangeRule rule = DepthRangeRule::kColmap;
  // Overrides for every image when > 0.
  double depth_min = -1;
  double depth_max = -1;
  // Fewer track points than this triggers the fallback.
  int min_num_points = 10;

  void Check() const;
};

struct SourceViews {
  image_t ref_id = 0;
  std::vector<image_t> src_ids;
  std::vector<double> scores;  // shared points (kColmap) or score (kMvsnet)
};

struct DepthRange {
  double min = -1;
  double max = -1;
  int num_points = 0;    // points the range was computed from
  std::string origin;    // "track points", "frustum points", "median of other images", "override"
};

// Pairwise overlap statistics of a sparse model, computed once.
class ViewGraph {
 public:
  explicit ViewGraph(const SparseModel& model);

  int NumShared(image_t a, image_t b) const;
  // Triangulation angle percentile (degrees) over the shared points; 0 if none.
  double AnglePercentile(image_t a, image_t b, double percentile) const;
  double MvsnetScore(image_t a, image_t b, const ViewSelectionOptions& options) const;

  // All images sharing points with `ref`, best first by `options.rule`.
  std::vector<std::pair<image_t, double>> Rank(image_t ref,
                                               const ViewSelectionOptions& options) const;

 private:
  const std::vector<float>* Angles(image_t a, image_t b) const;
  std::map<std::pair<image_t, image_t>, std::vector<float>> angles_;  // a < b, degrees
  std::vector<image_t> image_ids_;
};

// One SourceViews per reference image: every image of the model, or the
// references of `specs` (patch-match.cfg, named by specs_path in errors).
// References left without sources are dropped with a warning, like COLMAP.
std::vector<SourceViews> SelectSourceViews(const SparseModel& model,
                                           const ViewSelectionOptions& options,
                                           const std::vector<PatchMatchProblemSpec>* specs = nullptr,
                                           const std::string& specs_path = "");

// Camera z of the track points of every image (positive only, one per
// point and image), in one pass over the points.
std::map<image_t, std::vector<double>> TrackPointDepths(const SparseModel& model);

// The median of TrackPointDepths over all images: the scene depth that
// relative thresholds (eval's tau_rel) refer to; 0 without sparse points.
double MedianSceneDepth(const SparseModel& model);

// Depth range of every image; see the rules above. `sparse_dir` names the
// model in errors.
std::map<image_t, DepthRange> ComputeDepthRanges(const SparseModel& model,
                                                 const DepthRangeOptions& options,
                                                 const std::string& sparse_dir);

// Applies a rule to camera-z values (any order). Requires a non-empty input.
DepthRange DepthRangeFromDepths(std::vector<double> depths, DepthRangeRule rule);

// MVSNet pair.txt: number of views, then per view its index and
// "M id0 score0 id1 score1 ...", with 0-based indices in model order.
void WritePairFile(const std::string& path, const SparseModel& model,
                   const std::vector<SourceViews>& views);

}  // namespace wtmvs::bridge
