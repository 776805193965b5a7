// Point clouds in the binary little-endian PLY layout `colmap stereo_fusion`
// writes: float x, y, z, nx, ny, nz, uchar red, green, blue (27 bytes a
// vertex). The reader also accepts files with only x, y, z (+ any of the
// others) in any order, coordinates and normals in float or double, colours
// in uchar, and skips other scalar and list vertex properties (OpenMVS's
// per-point view_indices, say).
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace wtmvs::bridge {

struct PlyPoint {
  Eigen::Vector3f xyz = Eigen::Vector3f::Zero();
  Eigen::Vector3f normal = Eigen::Vector3f::Zero();
  std::array<uint8_t, 3> color = {0, 0, 0};
};

void WritePly(const std::string& path, const std::vector<PlyPoint>& points);
// Throws InputError naming the file for anything but binary little-endian
// vertex data with float or double coordinates, or data shorter than the
// header (list counts included) says.
std::vector<PlyPoint> ReadPly(const std::string& path);
// ReadPly on the bytes of a file; `path` names it in errors.
std::vector<PlyPoint> ParsePly(const std::vector<uint8_t>& bytes, const std::string& path);

}  // namespace wtmvs::bridge
