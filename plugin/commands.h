// The colmap-wtmvs commands. Each RunX(argc, argv) parses options and calls
// RunXImpl, which tests call directly. Exit codes: 0 ok, 1 error, 2 bad usage.
#pragma once

#include <string>
#include <vector>

#include "colmap_bridge/view_selection.h"
#include "fusion/depth_evaluation.h"
#include "fusion/point_cloud_evaluation.h"
#include "model/synth/synth_workspace.h"
#include "model/train/train_options.h"

namespace wtmvs::plugin {

struct Command {
  const char* name;
  int (*run)(int argc, char** argv);
  const char* summary;
};
const std::vector<Command>& Commands();

int RunHelp(int argc, char** argv);
int RunVersion(int argc, char** argv);

// synth: writes synthetic scenes with ground truth: COLMAP workspaces, the
// BlendedMVS training layout or images alone; output type "texture_list"
// writes RunSynthTextureListImpl's list instead.
int RunSynth(int argc, char** argv);
void RunSynthImpl(const std::string& workspace_path, const synth::SynthOptions& options,
                  const std::string& output_type = "workspace", int num_scenes = 1,
                  const std::string& pair_rule = "mvsnet");
// Writes WORKSPACE/textures.txt: one line per photograph of the texture
// pool's `texture_split` ("" = train, val, all), installed or not:
// "path<TAB>package<TAB>licence<TAB>train|val<TAB>1|0 (installed)", after a
// '#' header line. Returns the file's path.
std::string RunSynthTextureListImpl(const std::string& workspace_path, const std::string& texture_split);

// model_converter: sparse model BIN <-> TXT, like `colmap model_converter`.
int RunModelConverter(int argc, char** argv);
void RunModelConverterImpl(const std::string& input_path, const std::string& output_path,
                           const std::string& output_type);

// view_selection: validates a workspace and prints (and optionally writes as
// pair.txt) the source views and depth range of every image.
struct ViewSelectionCommandOptions {
  std::string workspace_path;
  bridge::ViewSelectionOptions views;
  bridge::DepthRangeOptions depth;
  bool use_patch_match_cfg = true;
  std::string output_path;  // pair.txt, optional
};
int RunViewSelection(int argc, char** argv);
std::vector<bridge::SourceViews> RunViewSelectionImpl(const ViewSelectionCommandOptions& options);

// dense: WT-MVSNet depth, normal and confidence maps for a workspace (the
// drop-in replacement of `colmap patch_match_stereo`).
int RunDense(int argc, char** argv);

// eval: depth maps of a workspace against GT depth maps (coverage, abs-rel,
// errors relative to each image's sparse depth range), or a point cloud
// against a GT point cloud (fusion/point_cloud_evaluation.h), optionally
// after aligning the workspace's frame onto the GT cameras.
int RunEval(int argc, char** argv);
fusion::DepthErrors RunEvalDepthImpl(const std::string& workspace_path, const std::string& gt_path,
                                     const std::string& input_type);
struct PointEvalCommandOptions {
  std::string workspace_path;
  std::string input_path;  // reconstructed PLY
  std::string gt_path;     // GT PLY
  double tau = -1;         // absolute threshold (GT units); <= 0: tau_rel x scene depth
  double tau_rel = 0.004;  // share of the median depth of the sparse points
  double outlier_cap = -1;  // <= 0: 10 x tau
  std::string alignment = "none";  // none, cameras or cameras_icp
  std::string gt_sparse_path;      // GT sparse model (for alignment)
  std::string bbox_path;

  void Check() const;
};
fusion::PointCloudScores RunEvalPointsImpl(const PointEvalCommandOptions& options);

// fusion: the built-in fusion of a workspace's maps (no COLMAP needed).
int RunFusion(int argc, char** argv);

// compare: our depth maps against another workspace's (e.g. PatchMatchStereo
// on a CUDA machine): per-image coverage and agreement; with GT, both scored.
int RunCompare(int argc, char** argv);
struct CompareRow {
  std::string name;
  double coverage = 0, other_coverage = 0;  // share of pixels with depth > 0
  double agreement = 0;       // of pixels valid in both: |d - o| / o <= 1 %
  double median_rel_diff = 0;
  bool has_gt = false;
  fusion::DepthErrors ours, other;
};
std::vector<CompareRow> RunCompareImpl(const std::string& workspace_path, const std::string& other_path,
                                       const std::string& input_type, const std::string& gt_path);

// pipeline: images -> COLMAP SfM (CPU) -> undistorted workspace -> dense ->
// fusion (-> mesh), each step skipped when its outputs exist.
int RunPipeline(int argc, char** argv);

// train: trains WT-MVSNet on an MVSNet-layout dataset.
int RunTrain(int argc, char** argv);
void RunTrainImpl(const train::TrainOptions& options);

}  // namespace wtmvs::plugin
