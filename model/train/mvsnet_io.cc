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

bridge::Mat ReadPfm(const std::string& path) { return ParsePfm(bridge::ReadFileBytes(path), path); }

bridge::Mat ParsePfm(const std::vector<uint8_t>& bytes, const std::string& path) {
  // Header: three whitespace-separated tokens ("Pf", "W H", "scale") each ending in one whitespace byte.
  size_t pos = 0, line = 1;  // line: of the last token read, for errors
  auto token = [&]() {
    while (pos < bytes.size() && std::isspace(bytes[pos])) line += bytes[pos++] == '\n';
    const size_t start = pos;
    while (pos < bytes.size() && !std::isspace(bytes[pos])) ++pos;
    if (pos >= bytes.size() || pos == start || pos - start > 32) ThrowInputError(path, "invalid PFM header");
    return std::string(bytes.begin() + start, bytes.begin() + pos);
  };
  const std::string magic = token();
  if (magic != "Pf" && magic != "PF") ThrowInputError(path, "not a PFM file (magic '" + magic + "')");
  const int channels = magic == "PF" ? 3 : 1;
  std::string t = token();
  const int width = static_cast<int>(bridge::ParseBoundedInt(t, path, line, "PFM width", 1, 1 << 16));
  t = token();
  const int height = static_cast<int>(bridge::ParseBoundedInt(t, path, line, "PFM height", 1, 1 << 16));
  t = token();
  const double scale = bridge::ParseFiniteDouble(t, path, line, "PFM scale");
  ++pos;  // the single whitespace byte before the data
  if (scale == 0) ThrowInputError(path, "PFM scale is 0");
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
  return ParseMvsnetCamera(bridge::ReadTextLines(path), path, default_num_depth);
}

MvsnetCamera ParseMvsnetCamera(const std::vector<std::string>& file_lines, const std::string& path,
                               int default_num_depth) {
  std::vector<std::string> lines;
  std::vector<size_t> line_nos;  // 1-based, in the file
  for (size_t i = 0; i < file_lines.size(); ++i) {
    const std::string t = bridge::Trim(file_lines[i]);
    if (t.empty()) continue;
    lines.push_back(t);
    line_nos.push_back(i + 1);
  }
  // extrinsic, 4 rows, intrinsic, 3 rows, depth line.
  if (lines.size() < 10 || lines[0] != "extrinsic" || lines[5] != "intrinsic") {
    ThrowInputError(path, "expected 'extrinsic', 4 rows, 'intrinsic', 3 rows and a depth line");
  }
  auto numbers = [&](size_t index, size_t expected_min, size_t expected_max) {
    std::vector<double> v;
    for (const auto& tok : bridge::SplitWhitespace(lines[index])) {
      v.push_back(bridge::ParseFiniteDouble(tok, path, line_nos[index], "camera number"));
    }
    if (v.size() < expected_min || v.size() > expected_max) {
      ThrowInputError(path, Str("line ", line_nos[index], ": '", lines[index], "' has ", v.size(), " numbers, expected ",
                                expected_min, expected_min == expected_max ? "" : Str("-", expected_max)));
    }
    return v;
  };
  MvsnetCamera camera;
  for (int r = 0; r < 4; ++r) {
    const auto row = numbers(1 + r, 4, 4);
    for (int c = 0; c < 4; ++c) camera.extrinsic(r, c) = row[c];
  }
  for (int r = 0; r < 3; ++r) {
    const auto row = numbers(6 + r, 3, 3);
    for (int c = 0; c < 3; ++c) camera.intrinsic(r, c) = row[c];
  }
  const auto depth = numbers(9, 2, 4);
  camera.depth_min = depth[0];
  if (depth.size() == 4) {
    camera.depth_max = depth[3];
  } else {
    const double num = depth.size() == 3 ? depth[2] : default_num_depth;
    if (!(num >= 2 && num <= 100000)) ThrowInputError(path, Str("line ", line_nos[9], ": invalid depth count ", num));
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

std::vector<ViewPair> ReadPairFile(const std::string& path) { return ParsePairFile(bridge::ReadTextLines(path), path); }

std::vector<ViewPair> ParsePairFile(const std::vector<std::string>& lines, const std::string& path) {
  struct Token {
    std::string text;
    size_t line_no;
  };
  std::vector<Token> tokens;
  for (size_t l = 0; l < lines.size(); ++l) {
    for (auto& t : bridge::SplitWhitespace(lines[l])) tokens.push_back({std::move(t), l + 1});
  }
  size_t i = 0;
  auto next = [&]() -> const Token& {
    if (i >= tokens.size()) ThrowInputError(path, "file ends early");
    return tokens[i++];
  };
  auto next_int = [&](const char* what, int64_t max_value) {
    const Token& t = next();
    return static_cast<int>(bridge::ParseBoundedInt(t.text, path, t.line_no, what, 0, max_value));
  };
  const int num = next_int("view count", 1000000);
  std::vector<ViewPair> pairs;
  for (int v = 0; v < num; ++v) {
    ViewPair pair;
    pair.ref = next_int("view id", 100000000);
    const int m = next_int("source count", 100000);
    for (int k = 0; k < m; ++k) {
      pair.srcs.push_back(next_int("source view id", 100000000));
      const Token& score = next();
      bridge::ParseFiniteDouble(score.text, path, score.line_no, "score");
    }
    pairs.push_back(std::move(pair));
  }
  return pairs;
}

}  // namespace wtmvs::train
