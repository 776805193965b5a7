// MVSNet-family dataset files: PFM depth maps, {id:08d}_cam.txt camera files
// and pair.txt view lists (DTU training and BlendedMVS layouts).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Dense>

#include "colmap_bridge/mat_io.h"

namespace wtmvs::train {

// PFM ("Pf" grey or "PF" colour; rows stored bottom to top; a negative scale
// means little-endian). Returns a 1- or 3-channel planar Mat, top row first.
// Throws bridge::InputError naming the file.
bridge::Mat ReadPfm(const std::string& path);
bridge::Mat ParsePfm(const std::vector<uint8_t>& bytes, const std::string& path);  // `path` names it in errors
void WritePfm(const std::string& path, const bridge::Mat& mat);

struct MvsnetCamera {
  Eigen::Matrix4d extrinsic = Eigen::Matrix4d::Identity();  // world to camera
  Eigen::Matrix3d intrinsic = Eigen::Matrix3d::Identity();
  // From the line after the intrinsics, interpreted by its field count:
  //   2: d_min interval (DTU; d_max = d_min + interval * (num_depth - 1))
  //   3: d_min interval num_depth
  //   4: d_min interval num_depth d_max (colmap2mvsnet, BlendedMVS)
  double depth_min = 0;
  double depth_max = 0;
};

// `default_num_depth` completes the 2-field form (192 for DTU).
MvsnetCamera ReadMvsnetCamera(const std::string& path, int default_num_depth = 192);
MvsnetCamera ParseMvsnetCamera(const std::vector<std::string>& lines, const std::string& path,
                               int default_num_depth = 192);
void WriteMvsnetCamera(const std::string& path, const MvsnetCamera& camera, int num_depth = 192);

// pair.txt: per reference view id its source view ids, best first.
struct ViewPair {
  int ref = 0;
  std::vector<int> srcs;
};
std::vector<ViewPair> ReadPairFile(const std::string& path);
std::vector<ViewPair> ParsePairFile(const std::vector<std::string>& lines, const std::string& path);

}  // namespace wtmvs::train
