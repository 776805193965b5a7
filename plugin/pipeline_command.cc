// images -> COLMAP SfM on CPU (feature_extractor, exhaustive_matcher, mapper)
// -> image_undistorter -> colmap-wtmvs dense -> fusion (-> poisson mesh),
// in the folder layout of `colmap automatic_reconstructor`:
//   WORKSPACE/database.db, WORKSPACE/sparse/N, WORKSPACE/dense/{images,sparse,stereo},
//   WORKSPACE/dense/fused.ply, WORKSPACE/dense/meshed-poisson.ply, WORKSPACE/logs/.
#include <glog/logging.h>

#include "colmap_bridge/colmap_process.h"
#include "colmap_bridge/errors.h"
#include "colmap_bridge/file_utils.h"
#include "colmap_bridge/sparse_model.h"
#include "model/dense_controller.h"
#include "plugin/command_util.h"
#include "plugin/commands.h"
#include "plugin/dense_option_args.h"
#include "plugin/option_manager.h"

namespace wtmvs::plugin {

namespace {

struct PipelineOptions {
  std::string image_path;
  std::string workspace_path;
  std::string camera_model = "SIMPLE_RADIAL";
  bool single_camera = true;
  int num_threads = -1;
  int undistort_max_image_size = 2000;  // COLMAP's automatic_reconstructor default

  void Check() const {
    bridge::CheckOption(bridge::DirExists(image_path), "image_path '" + image_path + "' is not a folder");
    bridge::CheckOption(!workspace_path.empty(), "workspace_path is required");
  }
};

void Step(const std::string& name, const PipelineOptions& options, const std::vector<std::string>& args) {
  const std::string log = bridge::JoinPaths(options.workspace_path, "logs/" + name + ".log");
  LOG(INFO) << "colmap " << name << " (log: " << log << ")";
  bridge::RunColmapOrThrow(name, args, log);
}

// The mapper's largest model (most registered images).
std::string LargestModel(const std::string& sparse_dir) {
  std::string best;
  size_t best_images = 0;
  for (int i = 0; bridge::DirExists(bridge::JoinPaths(sparse_dir, std::to_string(i))); ++i) {
    const std::string dir = bridge::JoinPaths(sparse_dir, std::to_string(i));
    const size_t n = bridge::ReadSparseModel(dir).images.size();
    LOG(INFO) << "SfM model " << dir << ": " << n << " registered images";
    if (n > best_images) best = dir, best_images = n;
  }
  if (best.empty()) bridge::ThrowInputError(sparse_dir, "the mapper reconstructed no model (too few matches?)");
  return best;
}

void RunPipelineImpl(const PipelineOptions& options, DenseOptionArgs* dense) {
  options.Check();
  const std::string& ws = options.workspace_path;
  bridge::CreateDirs(bridge::JoinPaths(ws, "logs"));
  const std::string db = bridge::JoinPaths(ws, "database.db");
  const std::string threads = std::to_string(options.num_threads);
  const std::string matched = bridge::JoinPaths(ws, "logs/matching.done");
  if (!bridge::FileExists(matched)) {
    Step("feature_extractor", options,
         {"feature_extractor", "--database_path", db, "--image_path", options.image_path,
          "--ImageReader.camera_model", options.camera_model, "--ImageReader.single_camera",
          options.single_camera ? "1" : "0", "--SiftExtraction.use_gpu", "0", "--SiftExtraction.num_threads", threads});
    Step("exhaustive_matcher", options,
         {"exhaustive_matcher", "--database_path", db, "--SiftMatching.use_gpu", "0", "--SiftMatching.num_threads",
          threads});
    bridge::WriteFileAtomically(matched, [](std::ostream& out) { out << "done\n"; }, false);
  } else {
    LOG(INFO) << "Features and matches exist (" << matched << "): skipped";
  }
  const std::string sparse = bridge::JoinPaths(ws, "sparse");
  if (!bridge::FileExists(bridge::JoinPaths(sparse, "0/images.bin"))) {
    bridge::CreateDirs(sparse);
    Step("mapper", options,
         {"mapper", "--database_path", db, "--image_path", options.image_path, "--output_path", sparse,
          "--Mapper.num_threads", threads});
  } else {
    LOG(INFO) << "Sparse model exists (" << sparse << "/0): skipped";
  }
  const std::string model = LargestModel(sparse);
  const std::string dense_dir = bridge::JoinPaths(ws, "dense");
  if (!bridge::FileExists(bridge::JoinPaths(dense_dir, "sparse/images.bin"))) {
    Step("image_undistorter", options,
         {"image_undistorter", "--image_path", options.image_path, "--input_path", model, "--output_path", dense_dir,
          "--output_type", "COLMAP", "--max_image_size", std::to_string(options.undistort_max_image_size)});
  } else {
    LOG(INFO) << "Undistorted workspace exists (" << dense_dir << "): skipped";
  }
  dense->options.workspace_path = dense_dir;
  if (bridge::FileExists(bridge::JoinPaths(dense_dir, "fused.ply")) && !dense->options.overwrite) {
    LOG(INFO) << "fused.ply exists: fusion skipped";
    dense->options.fusion = "none";
    dense->options.poisson_mesh = false;
  }
  model::RunDense(dense->options);
}

}  // namespace

int RunPipeline(int argc, char** argv) {
  PipelineOptions options;
  DenseOptionArgs dense;
  OptionManager manager("pipeline");
  manager.AddRequiredOption("image_path", &options.image_path, "Folder of input images.");
  manager.AddRequiredOption("workspace_path", &options.workspace_path, "Output folder (automatic_reconstructor layout).");
  manager.AddDefaultOption("Pipeline.camera_model", &options.camera_model, "COLMAP camera model for SfM.");
  manager.AddDefaultOption("Pipeline.single_camera", &options.single_camera, "All images share one camera.");
  manager.AddDefaultOption("Pipeline.num_threads", &options.num_threads, "COLMAP threads (-1: all).");
  manager.AddDefaultOption("Pipeline.undistort_max_image_size", &options.undistort_max_image_size,
                           "image_undistorter --max_image_size.");
  AddDenseOptions(&manager, &dense);
  return RunGuarded([&] {
    if (!manager.Parse(argc, argv)) return;
    FinishDenseOptions(&dense);
    RunPipelineImpl(options, &dense);
  });
}

}  // namespace wtmvs::plugin
