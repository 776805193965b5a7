// The colmap-wtmvs commands. Each RunX(argc, argv) parses options and calls
// RunXImpl, which tests call directly. Exit codes: 0 ok, 1 error, 2 bad usage.
#pragma once

#include <string>
#include <vector>

#include "colmap_bridge/view_selection.h"
#include "fusion/depth_evaluation.h"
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
// BlendedMVS training layout or images alone.
int RunSynth(int argc, char** argv);
void RunSynthImpl(const std::string& workspace_path, const synth::SynthOptions& options,
                  const std::string& output_type = "workspace", int num_scenes = 1);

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
// errors relative to each image's sparse depth range). Point-cloud scores
// come with the fusion issue.
int RunEval(int argc, char** argv);
fusion::DepthErrors RunEvalDepthImpl(const std::string& workspace_path, const std::string& gt_path,
                                     const std::string& input_type);

// train: trains WT-MVSNet on an MVSNet-layout dataset.
int RunTrain(int argc, char** argv);
void RunTrainImpl(const train::TrainOptions& options);

}  // namespace wtmvs::plugin
