#include "colmap_bridge/mat_io.h"

#include <cmath>
#include <cstring>

#include "colmap_bridge/errors.h"
#include "colmap_bridge/file_utils.h"

namespace wtmvs::bridge {

namespace {

constexpr size_t kMaxHeaderBytes = 64;
// 2^31 floats (8 GiB) is far beyond any dense map COLMAP writes.
constexpr uint64_t kMaxElements = uint64_t{1} << 31;

const char* KindName(MapKind kind) {
  switch (kind) {
    case MapKind::kDepth: return "depth map";
    case MapKind::kNormal: return "normal map";
    case MapKind::kConfidence: return "confidence map";
    case MapKind::kAny: break;
  }
  return "map";
}

void CheckShape(int width, int height, int channels, MapKind kind, const std::string& path) {
  if (width <= 0 || height <= 0 || channels <= 0) {
    ThrowInputError(path, Str(KindName(kind), " has size ", width, "x", height, "x", channels));
  }
  const int expected = ExpectedChannels(kind);
  if (expected != 0 && channels != expected) {
    ThrowInputError(path, Str(KindName(kind), " has ", channels, " channels, expected ", expected));
  }
}

}  // namespace

Mat::Mat(int width, int height, int channels, float fill)
    : width(width), height(height), channels(channels),
      data(static_cast<size_t>(width) * height * channels, fill) {}

int ExpectedChannels(MapKind kind) {
  switch (kind) {
    case MapKind::kDepth: return 1;
    case MapKind::kNormal: return 3;
    case MapKind::kConfidence: return 1;
    case MapKind::kAny: break;
  }
  return 0;
}

Mat ParseMat(const std::vector<uint8_t>& bytes, const std::string& path, MapKind kind) {
  // Header: three positive decimal integers, each followed by '&'.
  uint64_t dims[3] = {0, 0, 0};
  size_t pos = 0;
  for (int field = 0; field < 3; ++field) {
    const size_t start = pos;
    while (pos < bytes.size() && pos < kMaxHeaderBytes && bytes[pos] >= '0' && bytes[pos] <= '9') {
      dims[field] = dims[field] * 10 + (bytes[pos] - '0');
      if (dims[field] > kMaxElements) {
        ThrowInputError(path, Str("invalid ", KindName(kind), " header: dimension too large"));
      }
      ++pos;
    }
    if (pos == start || pos >= bytes.size() || bytes[pos] != '&') {
      ThrowInputError(path, Str("invalid ", KindName(kind),
                                " header: expected \"WIDTH&HEIGHT&CHANNELS&\" (COLMAP Mat format)"));
    }
    ++pos;
  }
  const uint64_t num = dims[0] * dims[1] * dims[2];
  if (dims[0] == 0 || dims[1] == 0 || dims[2] == 0 || num > kMaxElements) {
    ThrowInputError(path, Str(KindName(kind), " has invalid size ", dims[0], "x", dims[1], "x",
                              dims[2]));
  }
  Mat mat;
  mat.width = static_cast<int>(dims[0]);
  mat.height = static_cast<int>(dims[1]);
  mat.channels = static_cast<int>(dims[2]);
  CheckShape(mat.width, mat.height, mat.channels, kind, path);
  const uint64_t payload = bytes.size() - pos;
  if (payload != num * sizeof(float)) {
    ThrowInputError(path, Str(KindName(kind), " of ", mat.width, "x", mat.height, "x", mat.channels,
                              " needs ", num * sizeof(float), " payload bytes but has ", payload,
                              payload < num * sizeof(float) ? " (truncated)" : " (trailing data)"));
  }
  mat.data.resize(num);
  std::memcpy(mat.data.data(), bytes.data() + pos, num * sizeof(float));
  for (size_t i = 0; i < mat.data.size(); ++i) {
    if (!std::isfinite(mat.data[i])) {
      const size_t plane = static_cast<size_t>(mat.width) * mat.height;
      ThrowInputError(path, Str(KindName(kind), " has a non-finite value at row ",
                                (i % plane) / mat.width, ", col ", i % mat.width, ", channel ",
                                i / plane));
    }
  }
  return mat;
}

Mat ReadMat(const std::string& path, MapKind kind) {
  return ParseMat(ReadFileBytes(path), path, kind);
}

std::vector<uint8_t> SerializeMat(const Mat& mat, const std::string& path, MapKind kind) {
  CheckShape(mat.width, mat.height, mat.channels, kind, path);
  if (mat.data.size() != static_cast<size_t>(mat.width) * mat.height * mat.channels) {
    ThrowInputError(path, "internal error: map data size does not match its dimensions");
  }
  for (float v : mat.data) {
    if (!std::isfinite(v)) ThrowInputError(path, "refusing to write a non-finite value");
  }
  const std::string header = Str(mat.width, "&", mat.height, "&", mat.channels, "&");
  std::vector<uint8_t> bytes(header.size() + mat.data.size() * sizeof(float));
  std::memcpy(bytes.data(), header.data(), header.size());
  std::memcpy(bytes.data() + header.size(), mat.data.data(), mat.data.size() * sizeof(float));
  return bytes;
}

void WriteMat(const std::string& path, const Mat& mat, MapKind kind) {
  const std::vector<uint8_t> bytes = SerializeMat(mat, path, kind);
  WriteFileAtomically(path, [&](std::ostream& out) {
    out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  });
}

DepthNormal ReadDepthAndNormal(const std::string& depth_path, const std::string& normal_path) {
  DepthNormal maps{ReadMat(depth_path, MapKind::kDepth), ReadMat(normal_path, MapKind::kNormal)};
  if (!maps.depth.SameSize(maps.normal)) {
    ThrowInputError(normal_path, Str("normal map is ", maps.normal.width, "x", maps.normal.height,
                                     " but its depth map ", depth_path, " is ", maps.depth.width,
                                     "x", maps.depth.height));
  }
  return maps;
}

}  // namespace wtmvs::bridge
