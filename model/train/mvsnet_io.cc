#include "model/train/mvsnet_io.h"

#include <cctype>
#include <cmath>
#include <cstring>
#include <sstream>

#include "colmap_bridge/errors.h"
#include "colmap_bridge/file_utils.h"

namespace wtmvs::train {

using bridge::Str;
using bridge::ThrowInputError;

bridge::Mat ReadPfm(const std::string& path) {
  const std::vector<uint8_t> bytes = bridge::ReadFileBytes(path);
  // Header: three whitespace-separated tokens ("Pf", "W H", "scale") each ending in one whitespace byte.
  size_t pos = 0;
  auto token = [&]() {
    while (pos < bytes.size() && std::isspace(bytes[pos])) ++pos;
    const size_t start = pos;
    while (pos < bytes.size() && !std::isspace(bytes[pos])) ++pos;
    if (pos >= bytes.size() || pos == start || pos - start > 32) ThrowInputError(path, "invalid PFM header");
    return std::string(bytes.begin() + start, bytes.begin() + pos);
  };
  const std::string magic = token();
  if (magic != "Pf" && magic != "PF") ThrowInputError(path, "not a PFM file (magic '" + magic + "')");
  const int channels = magic == "PF" ? 3 : 1;
  int width = 0, height = 0;
  double scale = 0;
  try {
    width = std::stoi(token());
    height = std::stoi(token());
    scale = std::stod(token());
  } catch (const std::logic_error&) {
    ThrowInputError(path, "invalid PFM header numbers");
  }
  ++pos;  // the single whitespace byte before the data
  if (width <= 0 || height <= 0 || width > (1 << 16) || height > (1 << 16) || scale == 0) {
    ThrowInputError(path, Str("invalid PFM size ", width, "x", height, " or scale ", scale));
  }
  if (scale > 0) ThrowInputError(path, "big-endian PFM files are not supported");
  const size_t n = static_cast<size_t>(width) * height * channels;
  if (bytes.size() - pos != n * 4) {
    ThrowInputError(path, Str("PFM payload is ", bytes.size() - pos, " bytes, expected ", n * 4));
  }
  bridge::Mat mat(width, height, channels);
  for (int r = 0; r < height; ++r) {
    const int src_row = height - 1 - r;  // bottom to top
    for (int c = 0; c < width; ++c) {
      for (int ch = 0; ch < channels; ++ch) {
        float v;
        std::memcpy(&v, bytes.data() + pos + 4 * ((static_cast<size_t>(src_row) * width + c) * channels + ch), 4);
        mat.At(r, c, ch) = std::isfinite(v) ? v : 0.f;
      }
    }
  }
  return mat;
}

void WritePfm(const std::string& path, const bridge::Mat& mat) {
  bridge::WriteFileAtomically(path, [&](std::ostream& out) {
    out << (mat.channels == 3 ? "PF" : "Pf") << "\n" << mat.width << " " << mat.height << "\n-1\n";
    for (int r = mat.height - 1; r >= 0; --r) {
      for (int c = 0; c < mat.width; ++c) {
        for (int ch = 0; ch < mat.channels; ++ch) {
          const float v = mat.At(r, c, ch);
          out.write(reinterpret_cast<const char*>(&v), 4);
        }
      }
    }
  });
}

MvsnetCamera ReadMvsnetCamera(const std::string& path, int default_num_depth) {
  std::vector<std::string> lines;
  for (const auto& line : bridge::ReadTextLines(path)) {
    const std::string t = bridge::Trim(line);
    if (!t.empty()) lines.push_back(t);
  }
  // extrinsic, 4 rows, intrinsic, 3 rows, depth line.
  if (lines.size() < 10 || lines[0] != "extrinsic" || lines[5] != "intrinsic") {
    ThrowInputError(path, "expected 'extrinsic', 4 rows, 'intrinsic', 3 rows and a depth line");
  }
  auto numbers = [&](const std::string& line, size_t expected_min, size_t expected_max) {
    std::vector<double> v;
    for (const auto& tok : bridge::SplitWhitespace(line)) {
      try {
        v.push_back(std::stod(tok));
      } catch (const std::logic_error&) {
        ThrowInputError(path, "invalid number '" + tok + "'");
      }
    }
    if (v.size() < expected_min || v.size() > expected_max) {
      ThrowInputError(path, Str("line '", line, "' has ", v.size(), " numbers"));
    }
    return v;
  };
  MvsnetCamera camera;
  for (int r = 0; r < 4; ++r) {
    const auto row = numbers(lines[1 + r], 4, 4);
    for (int c = 0; c < 4; ++c) camera.extrinsic(r, c) = row[c];
  }
  for (int r = 0; r < 3; ++r) {
    const auto row = numbers(lines[6 + r], 3, 3);
    for (int c = 0; c < 3; ++c) camera.intrinsic(r, c) = row[c];
  }
  const auto depth = numbers(lines[9], 2, 4);
  camera.depth_min = depth[0];
  if (depth.size() == 4) {
    camera.depth_max = depth[3];
  } else {
    const double num = depth.size() == 3 ? depth[2] : default_num_depth;
    camera.depth_max = depth[0] + depth[1] * (num - 1);
  }
  if (!(camera.depth_min > 0 && camera.depth_max > camera.depth_min)) {
    ThrowInputError(path, Str("invalid depth range [", camera.depth_min, ", ", camera.depth_max, "]"));
  }
  return camera;
}

void WriteMvsnetCamera(const std::string& path, const MvsnetCamera& camera, int num_depth) {
  bridge::WriteFileAtomically(
      path,
      [&](std::ostream& out) {
        out.precision(10);
        out << "extrinsic\n";
        for (int r = 0; r < 4; ++r) out << camera.extrinsic(r, 0) << " " << camera.extrinsic(r, 1) << " "
                                         << camera.extrinsic(r, 2) << " " << camera.extrinsic(r, 3) << "\n";
        out << "\nintrinsic\n";
        for (int r = 0; r < 3; ++r) out << camera.intrinsic(r, 0) << " " << camera.intrinsic(r, 1) << " "
                                         << camera.intrinsic(r, 2) << "\n";
        const double interval = (camera.depth_max - camera.depth_min) / (num_depth - 1);
        out << "\n" << camera.depth_min << " " << interval << " " << num_depth << " " << camera.depth_max << "\n";
      },
      /*binary=*/false);
}

std::vector<ViewPair> ReadPairFile(const std::string& path) {
  std::vector<std::string> tokens;
  for (const auto& line : bridge::ReadTextLines(path)) {
    for (const auto& t : bridge::SplitWhitespace(line)) tokens.push_back(t);
  }
  size_t i = 0;
  auto next = [&]() -> double {
    if (i >= tokens.size()) ThrowInputError(path, "file ends early");
    try {
      return std::stod(tokens[i++]);
    } catch (const std::logic_error&) {
      ThrowInputError(path, "invalid number '" + tokens[i - 1] + "'");
    }
  };
  const int num = static_cast<int>(next());
  if (num < 0 || num > 1000000) ThrowInputError(path, Str("invalid view count ", num));
  std::vector<ViewPair> pairs;
  for (int v = 0; v < num; ++v) {
    ViewPair pair;
    pair.ref = static_cast<int>(next());
    const int m = static_cast<int>(next());
    if (m < 0 || m > 100000) ThrowInputError(path, Str("invalid source count ", m));
    for (int k = 0; k < m; ++k) {
      pair.srcs.push_back(static_cast<int>(next()));
      next();  // score
    }
    pairs.push_back(std::move(pair));
  }
  return pairs;
}

}  // namespace wtmvs::train
