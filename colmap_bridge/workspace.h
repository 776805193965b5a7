// The undistorted dense workspace that `colmap image_undistorter` writes:
//
//   DIR/images/NAME                    undistorted images
//   DIR/sparse/{cameras,images,points3D}.{bin|txt}
//   DIR/stereo/{depth_maps,normal_maps,consistency_graphs}/NAME.<type>.bin
//   DIR/stereo/confidence_maps/NAME.bin        (ours)
//   DIR/stereo/patch-match.cfg         problems: NAME / "__all__" | "__auto__, N" | a, b, ...
//   DIR/stereo/fusion.cfg              one image name per line, nothing else
#pragma once

#include <string>
#include <vector>

#include "colmap_bridge/sparse_model.h"

namespace wtmvs::bridge {

enum class InputType { kPhotometric, kGeometric };
const char* InputTypeName(InputType type);
// "photometric" | "geometric"; throws std::invalid_argument otherwise.
InputType ParseInputType(const std::string& name);

// One reference image of patch-match.cfg and how its sources are given.
struct PatchMatchProblemSpec {
  enum class Sources { kAll, kAuto, kList };
  std::string ref_name;
  Sources sources = Sources::kAuto;
  int num_auto = 20;                  // the N of "__auto__, N"
  std::vector<std::string> src_names;  // for kList
};

// Parses patch-match.cfg as COLMAP does: lines trimmed, empty lines and '#'
// comments skipped, the rest taken in pairs. Names are not checked here.
std::vector<PatchMatchProblemSpec> ParsePatchMatchConfig(const std::vector<std::string>& lines,
                                                         const std::string& path);
std::vector<PatchMatchProblemSpec> ReadPatchMatchConfig(const std::string& path);
void WritePatchMatchConfig(const std::string& path,
                           const std::vector<PatchMatchProblemSpec>& problems);

// fusion.cfg: names only (COLMAP rejects comments and __auto__ there).
std::vector<std::string> ReadFusionConfig(const std::string& path);
void WriteFusionConfig(const std::string& path, const std::vector<std::string>& names);

class Workspace {
 public:
  // Checks that DIR exists and has images/ and sparse/.
  explicit Workspace(std::string path);

  const std::string& path() const { return path_; }
  std::string ImagesDir() const;
  std::string SparseDir() const;
  std::string StereoDir() const;
  std::string ImagePath(const std::string& name) const;
  std::string DepthMapPath(const std::string& name, InputType type) const;
  std::string NormalMapPath(const std::string& name, InputType type) const;
  std::string ConsistencyGraphPath(const std::string& name, InputType type) const;
  std::string ConfidenceMapPath(const std::string& name) const;
  std::string PatchMatchConfigPath() const;
  std::string FusionConfigPath() const;

  // Reads and validates sparse/ (cached after the first call).
  const SparseModel& Model() const;

  // Image names in model order (the MVS image index order of COLMAP).
  std::vector<std::string> ImageNames() const;

  // Throws InputError naming every image of the model whose file is missing.
  void CheckImagesExist() const;

  // Creates stereo/{depth_maps,normal_maps,consistency_graphs,confidence_maps}
  // and the subfolders that image names with '/' need.
  void CreateStereoDirs() const;

  // Reads fusion.cfg and checks every name against the model.
  std::vector<std::string> ReadCheckedFusionConfig() const;

 private:
  std::string path_;
  mutable bool model_loaded_ = false;
  mutable SparseModel model_;
};

}  // namespace wtmvs::bridge
