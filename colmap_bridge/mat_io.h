// COLMAP's dense maps (mvs::Mat<float>): an ASCII header "W&H&C&" followed by
// W*H*C little-endian float32 values in planar layout, element (row, col, ch)
// at index ch*W*H + row*W + col. Used for depth maps (C = 1, camera z, <= 0
// invalid), normal maps (C = 3, unit camera-frame normals, (0,0,0) invalid) and
// our confidence maps (C = 1).
//
// COLMAP validates none of this; our reader checks the header syntax, the exact
// payload size, the channel count per kind and that every value is finite.
#pragma once

#include <string>
#include <vector>

namespace wtmvs::bridge {

enum class MapKind { kAny, kDepth, kNormal, kConfidence };

struct Mat {
  int width = 0;
  int height = 0;
  int channels = 0;
  std::vector<float> data;  // planar, size width * height * channels

  Mat() = default;
  Mat(int width, int height, int channels, float fill = 0.f);

  float& At(int row, int col, int ch = 0) {
    return data[(static_cast<size_t>(ch) * height + row) * width + col];
  }
  float At(int row, int col, int ch = 0) const {
    return data[(static_cast<size_t>(ch) * height + row) * width + col];
  }
  bool SameSize(const Mat& other) const {
    return width == other.width && height == other.height;
  }
};

// Channel count a kind must have (0 for kAny).
int ExpectedChannels(MapKind kind);

// Parses and validates a map file; throws InputError naming the file.
Mat ReadMat(const std::string& path, MapKind kind = MapKind::kAny);
// Parses from memory (used by ReadMat and the fuzzer); `path` names the source.
Mat ParseMat(const std::vector<uint8_t>& bytes, const std::string& path, MapKind kind);

// Serialises to bytes / writes atomically. Refuses (InputError) maps with
// non-finite values, a wrong channel count for `kind` or a zero size: nothing
// invalid ever reaches the disk.
std::vector<uint8_t> SerializeMat(const Mat& mat, const std::string& path, MapKind kind);
void WriteMat(const std::string& path, const Mat& mat, MapKind kind = MapKind::kAny);

// Reads a depth and a normal map and checks that their sizes match.
struct DepthNormal {
  Mat depth;
  Mat normal;
};
DepthNormal ReadDepthAndNormal(const std::string& depth_path, const std::string& normal_path);

}  // namespace wtmvs::bridge
