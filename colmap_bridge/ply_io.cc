#include "colmap_bridge/ply_io.h"

#include <algorithm>
#include <cstring>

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

namespace {

// One vertex property: a scalar of `size` bytes, or a list (`count_size`-byte
// count, then that many `size`-byte items). kind: 'f' float32, 'd' float64,
// 'u' uint8, 'i' another integer type (read by nobody, skipped).
struct PlyProperty {
  std::string name;
  size_t size = 0;
  size_t count_size = 0;  // > 0: a list
  char kind = 'i';
};

// Byte size and kind of a PLY scalar type name (both spellings); 0 if unknown.
size_t PlyTypeSize(const std::string& type, char* kind) {
  *kind = 'i';
  if (type == "float" || type == "float32") return *kind = 'f', 4;
  if (type == "double" || type == "float64") return *kind = 'd', 8;
  if (type == "uchar" || type == "uint8") return *kind = 'u', 1;
  if (type == "char" || type == "int8") return 1;
  if (type == "short" || type == "int16" || type == "ushort" || type == "uint16") return 2;
  if (type == "int" || type == "int32" || type == "uint" || type == "uint32") return 4;
  return 0;
}

}  // namespace

std::vector<PlyPoint> ParsePly(const std::vector<uint8_t>& bytes, const std::string& path) {
  const std::string text(bytes.begin(), bytes.begin() + std::min<size_t>(bytes.size(), 4096));
  const size_t end = text.find("end_header\n");
  if (text.rfind("ply\n", 0) != 0 || end == std::string::npos) ThrowInputError(path, "not a PLY file");
  size_t count = 0, min_stride = 0;
  bool in_vertex = false, seen_vertex = false;
  std::vector<PlyProperty> props;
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
      PlyProperty prop;
      char count_kind = 'i';
      if (t.size() == 5 && t[1] == "list") {  // e.g. OpenMVS's "property list uint8 uint32 view_indices"
        prop.count_size = PlyTypeSize(t[2], &count_kind);
        prop.size = PlyTypeSize(t[3], &prop.kind);
        prop.name = t[4];
      } else if (t.size() == 3) {
        prop.size = PlyTypeSize(t[1], &prop.kind);
        prop.name = t[2];
      }
      if (prop.size == 0 || (prop.count_size == 0 && t[1] == "list") ||
          (prop.count_size > 0 && (count_kind == 'f' || count_kind == 'd'))) {
        ThrowInputError(path, Str("line ", line + 1, ": unsupported vertex property '", header[line], "'"));
      }
      min_stride += prop.count_size > 0 ? prop.count_size : prop.size;
      props.push_back(prop);
    }
  }
  auto find = [&](const char* name) -> const PlyProperty* {
    for (const PlyProperty& p : props) {
      if (p.name == name && p.count_size == 0) return &p;
    }
    return nullptr;
  };
  for (const char* axis : {"x", "y", "z"}) {
    const PlyProperty* p = find(axis);
    if (p == nullptr || (p->kind != 'f' && p->kind != 'd')) ThrowInputError(path, "vertex has no float x, y, z");
  }
  const size_t data = end + std::strlen("end_header\n");
  const size_t available = bytes.size() - data;
  if (min_stride == 0 || available / min_stride < count) {
    ThrowInputError(path, Str("PLY data truncated: ", count, " vertices need at least ", count * min_stride,
                              " bytes, ", available, " follow the header"));
  }
  std::vector<PlyPoint> points(count);
  size_t at = data;
  for (size_t i = 0; i < count; ++i) {
    PlyPoint& point = points[i];
    for (const PlyProperty& prop : props) {
      size_t size = prop.size;
      if (prop.count_size > 0) {
        if (bytes.size() - at < prop.count_size) ThrowInputError(path, Str("PLY data truncated at vertex ", i));
        uint64_t n = 0;
        std::memcpy(&n, bytes.data() + at, prop.count_size);  // little endian
        at += prop.count_size;
        if (n > (bytes.size() - at) / prop.size) ThrowInputError(path, Str("PLY data truncated at vertex ", i));
        size = static_cast<size_t>(n) * prop.size;
      } else if (bytes.size() - at < size) {
        ThrowInputError(path, Str("PLY data truncated at vertex ", i));
      }
      if (prop.count_size == 0 && prop.kind != 'i') {
        float value = 0;
        if (prop.kind == 'f') {
          std::memcpy(&value, bytes.data() + at, 4);
        } else if (prop.kind == 'd') {
          double v;
          std::memcpy(&v, bytes.data() + at, 8);
          value = static_cast<float>(v);
        }
        const uint8_t byte = bytes[at];
        const std::string& n = prop.name;
        if (n == "x" || n == "y" || n == "z") point.xyz[n[0] - 'x'] = value;
        if (n == "nx" || n == "ny" || n == "nz") point.normal[n[1] - 'x'] = prop.kind == 'u' ? 0.f : value;
        if (prop.kind == 'u' && n == "red") point.color[0] = byte;
        if (prop.kind == 'u' && n == "green") point.color[1] = byte;
        if (prop.kind == 'u' && n == "blue") point.color[2] = byte;
      }
      at += size;
    }
    if (!point.xyz.allFinite()) ThrowInputError(path, Str("vertex ", i, " has a non-finite coordinate"));
    if (!point.normal.allFinite()) point.normal.setZero();
  }
  return points;
}

}  // namespace wtmvs::bridge
