#include "colmap_bridge/ply_io.h"

#include <algorithm>
#include <cstring>
#include <map>

#include "colmap_bridge/errors.h"
#include "colmap_bridge/file_utils.h"

namespace wtmvs::bridge {

void WritePly(const std::string& path, const std::vector<PlyPoint>& points) {
  WriteFileAtomically(path, [&](std::ostream& out) {
    out << "ply\nformat binary_little_endian 1.0\nelement vertex " << points.size()
        << "\nproperty float x\nproperty float y\nproperty float z\nproperty float nx\nproperty float ny\n"
           "property float nz\nproperty uchar red\nproperty uchar green\nproperty uchar blue\nend_header\n";
    for (const auto& p : points) {
      out.write(reinterpret_cast<const char*>(p.xyz.data()), 12);
      out.write(reinterpret_cast<const char*>(p.normal.data()), 12);
      out.write(reinterpret_cast<const char*>(p.color.data()), 3);
    }
  });
}

std::vector<PlyPoint> ReadPly(const std::string& path) { return ParsePly(ReadFileBytes(path), path); }

std::vector<PlyPoint> ParsePly(const std::vector<uint8_t>& bytes, const std::string& path) {
  const std::string text(bytes.begin(), bytes.begin() + std::min<size_t>(bytes.size(), 4096));
  const size_t end = text.find("end_header\n");
  if (text.rfind("ply\n", 0) != 0 || end == std::string::npos) ThrowInputError(path, "not a PLY file");
  size_t count = 0, stride = 0;
  bool in_vertex = false, seen_vertex = false;
  std::map<std::string, std::pair<size_t, char>> props;  // name -> (offset, 'f' | 'u')
  const std::vector<std::string> header = Split(text.substr(0, end), '\n');
  for (size_t line = 0; line < header.size(); ++line) {
    const std::vector<std::string> t = SplitWhitespace(header[line]);
    if (t.empty()) continue;
    if (t[0] == "format" && (t.size() < 2 || t[1] != "binary_little_endian")) {
      ThrowInputError(path, "only binary_little_endian PLY files are supported");
    }
    if (t[0] == "element") {
      // Elements after the vertices (faces) are ignored; before them unsupported.
      in_vertex = t.size() == 3 && t[1] == "vertex";
      if (!in_vertex && !seen_vertex) ThrowInputError(path, "the vertex element must come first");
      if (in_vertex) {
        if (seen_vertex) ThrowInputError(path, Str("line ", line + 1, ": a second vertex element"));
        count = static_cast<size_t>(ParseBoundedInt(t[2], path, line + 1, "vertex count", 0, int64_t{1} << 40));
        seen_vertex = true;
      }
    }
    if (t[0] == "property" && in_vertex) {
      const std::string& type = t.size() == 3 ? t[1] : "";
      const size_t size = (type == "float" || type == "float32") ? 4 : (type == "uchar" || type == "uint8") ? 1 : 0;
      if (size == 0) ThrowInputError(path, Str("line ", line + 1, ": unsupported vertex property '", header[line], "'"));
      props[t[2]] = {stride, size == 4 ? 'f' : 'u'};
      stride += size;
    }
  }
  for (const char* axis : {"x", "y", "z"}) {
    if (!props.count(axis) || props[axis].second != 'f') ThrowInputError(path, "vertex has no float x, y, z");
  }
  const size_t data = end + std::strlen("end_header\n");
  if ((bytes.size() - data) / stride < count) {
    ThrowInputError(path, Str("PLY data truncated: ", count, " vertices need ", count * stride, " bytes, ",
                              bytes.size() - data, " follow the header"));
  }
  auto get_float = [&](size_t i, const char* name, float fallback) {
    const auto it = props.find(name);
    if (it == props.end() || it->second.second != 'f') return fallback;
    float v;
    std::memcpy(&v, bytes.data() + data + i * stride + it->second.first, 4);
    return v;
  };
  auto get_byte = [&](size_t i, const char* name) -> uint8_t {
    const auto it = props.find(name);
    if (it == props.end() || it->second.second != 'u') return 0;
    return bytes[data + i * stride + it->second.first];
  };
  std::vector<PlyPoint> points(count);
  for (size_t i = 0; i < count; ++i) {
    points[i].xyz = Eigen::Vector3f(get_float(i, "x", 0), get_float(i, "y", 0), get_float(i, "z", 0));
    if (!points[i].xyz.allFinite()) ThrowInputError(path, Str("vertex ", i, " has a non-finite coordinate"));
    points[i].normal = Eigen::Vector3f(get_float(i, "nx", 0), get_float(i, "ny", 0), get_float(i, "nz", 0));
    if (!points[i].normal.allFinite()) points[i].normal.setZero();
    points[i].color = {get_byte(i, "red"), get_byte(i, "green"), get_byte(i, "blue")};
  }
  return points;
}

}  // namespace wtmvs::bridge
