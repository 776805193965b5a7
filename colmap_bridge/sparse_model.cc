#include "colmap_bridge/sparse_model.h"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <iomanip>
#include <sstream>
#include <stdexcept>

#include <Eigen/Geometry>
#include <glog/logging.h>

#include "colmap_bridge/binary_io.h"
#include "colmap_bridge/errors.h"
#include "colmap_bridge/file_utils.h"

namespace wtmvs::bridge {

namespace {

// Smallest on-disk record sizes, used to reject garbage counts early.
constexpr uint64_t kMinCameraBytes = 4 + 4 + 8 + 8;
constexpr uint64_t kMinImageBytes = 4 + 7 * 8 + 4 + 1 + 8;
constexpr uint64_t kPoint2DBytes = 8 + 8 + 8;
constexpr uint64_t kMinPoint3DBytes = 8 + 3 * 8 + 3 + 8 + 8;
constexpr uint64_t kTrackElementBytes = 4 + 4;

void CheckCameraParams(const Camera& camera, const std::string& where) {
  const CameraModelInfo* model = FindCameraModel(camera.model_id);
  if (model == nullptr) {
    ThrowInputError(where, Str("camera ", camera.camera_id, " has unknown camera model id ",
                               camera.model_id, " (known: 0-17)"));
  }
  if (static_cast<int>(camera.params.size()) != model->num_params) {
    ThrowInputError(where, Str("camera ", camera.camera_id, " (", model->name, ") has ",
                               camera.params.size(), " parameters, expected ",
                               model->num_params, " (", model->params_info, ")"));
  }
  if (camera.width == 0 || camera.height == 0) {
    ThrowInputError(where, Str("camera ", camera.camera_id, " has size ", camera.width, "x",
                               camera.height));
  }
  for (double p : camera.params) {
    if (!std::isfinite(p)) {
      ThrowInputError(where, Str("camera ", camera.camera_id, " has a non-finite parameter"));
    }
  }
}

// ---- Text parsing helpers -------------------------------------------------

class TextParser {
 public:
  TextParser(const std::string& path, size_t line_no) : path_(path), line_no_(line_no) {}

  [[noreturn]] void Fail(const std::string& problem) const {
    ThrowInputError(path_, Str("line ", line_no_, ": ", problem));
  }

  double Double(const std::string& token, const char* what) const {
    return ParseFiniteDouble(token, path_, line_no_, what);
  }

  uint64_t UInt(const std::string& token, const char* what, uint64_t max) const {
    errno = 0;
    char* end = nullptr;
    if (token.empty() || token[0] == '-' || token[0] == '+') {
      Fail(Str("invalid ", what, " '", token, "'"));
    }
    const unsigned long long value = std::strtoull(token.c_str(), &end, 10);
    if (end != token.c_str() + token.size() || errno == ERANGE || value > max) {
      Fail(Str("invalid ", what, " '", token, "'"));
    }
    return value;
  }

 private:
  const std::string& path_;
  size_t line_no_;
};

bool IsDataLine(const std::string& trimmed) { return !trimmed.empty() && trimmed[0] != '#'; }

constexpr uint64_t kMaxU32 = std::numeric_limits<uint32_t>::max();
constexpr uint64_t kMaxU64 = std::numeric_limits<uint64_t>::max();

// %.17g, exactly like COLMAP's `stream.precision(17)`.
class TextWriter {
 public:
  TextWriter() { line_.precision(17); }
  template <typename T>
  TextWriter& operator<<(const T& v) {
    line_ << v;
    return *this;
  }
  std::string str() const { return line_.str(); }

 private:
  std::ostringstream line_;
};

std::string FormatMean(double v) {
  std::ostringstream s;
  s.precision(17);
  s << v;
  return s.str();
}

}  // namespace

// ---- Geometry ---------------------------------------------------------------

const CameraModelInfo& Camera::Model() const {
  const CameraModelInfo* model = FindCameraModel(model_id);
  if (model == nullptr) throw std::logic_error(Str("unknown camera model id ", model_id));
  return *model;
}

Eigen::Vector4d NormalizeQuaternion(const Eigen::Vector4d& qvec) {
  const double norm = qvec.norm();
  if (norm == 0) return Eigen::Vector4d(1, 0, 0, 0);
  return qvec / norm;
}

Eigen::Matrix3d QuaternionToRotationMatrix(const Eigen::Vector4d& qvec) {
  const Eigen::Vector4d q = NormalizeQuaternion(qvec);
  return Eigen::Quaterniond(q(0), q(1), q(2), q(3)).toRotationMatrix();
}

Eigen::Vector4d RotationMatrixToQuaternion(const Eigen::Matrix3d& R) {
  const Eigen::Quaterniond q(R);
  return NormalizeQuaternion(Eigen::Vector4d(q.w(), q.x(), q.y(), q.z()));
}

Eigen::Matrix3d Image::RotationMatrix() const { return QuaternionToRotationMatrix(qvec); }

Eigen::Vector3d Image::ProjectionCenter() const { return -RotationMatrix().transpose() * tvec; }

image_t SparseModel::ImageIdByName(const std::string& name, const std::string& source) const {
  for (const auto& [id, image] : images) {
    if (image.name == name) return id;
  }
  ThrowInputError(source, Str("image '", name, "' is not in the sparse model"));
}

double SparseModel::MeanObservationsPerImage() const {
  if (images.empty()) return 0;
  uint64_t num = 0;
  for (const auto& [id, image] : images) {
    for (const auto& p : image.points2D) num += p.HasPoint3D() ? 1 : 0;
  }
  return static_cast<double>(num) / static_cast<double>(images.size());
}

double SparseModel::MeanTrackLength() const {
  if (points3D.empty()) return 0;
  uint64_t num = 0;
  for (const auto& [id, point] : points3D) num += point.track.size();
  return static_cast<double>(num) / static_cast<double>(points3D.size());
}

// ---- Binary -----------------------------------------------------------------

std::map<camera_t, Camera> ReadCamerasBinary(const std::string& path) {
  return ParseCamerasBinary(ReadFileBytes(path), path);
}

std::map<camera_t, Camera> ParseCamerasBinary(const std::vector<uint8_t>& bytes, const std::string& path) {
  BinaryReader in(bytes, path);
  const uint64_t num = in.Read<uint64_t>("the number of cameras");
  in.RequireRecords(num, kMinCameraBytes, "camera");
  std::map<camera_t, Camera> cameras;
  for (uint64_t i = 0; i < num; ++i) {
    Camera camera;
    camera.camera_id = in.Read<uint32_t>("camera_id");
    camera.model_id = in.Read<int32_t>("model_id");
    camera.width = in.Read<uint64_t>("width");
    camera.height = in.Read<uint64_t>("height");
    const CameraModelInfo* model = FindCameraModel(camera.model_id);
    if (model == nullptr) {
      in.Fail(Str("camera ", camera.camera_id, " has unknown camera model id ", camera.model_id,
                  " (known: 0-17)"));
    }
    for (int p = 0; p < model->num_params; ++p) camera.params.push_back(in.Read<double>("params"));
    CheckCameraParams(camera, path);
    if (!cameras.emplace(camera.camera_id, camera).second) {
      in.Fail(Str("duplicate camera_id ", camera.camera_id));
    }
  }
  if (in.Remaining() != 0) {
    in.Fail(Str(in.Remaining(), " unexpected trailing bytes after ", num, " cameras"));
  }
  return cameras;
}

std::map<image_t, Image> ReadImagesBinary(const std::string& path) {
  return ParseImagesBinary(ReadFileBytes(path), path);
}

std::map<image_t, Image> ParseImagesBinary(const std::vector<uint8_t>& bytes, const std::string& path) {
  BinaryReader in(bytes, path);
  const uint64_t num = in.Read<uint64_t>("the number of images");
  in.RequireRecords(num, kMinImageBytes, "image");
  std::map<image_t, Image> images;
  for (uint64_t i = 0; i < num; ++i) {
    Image image;
    image.image_id = in.Read<uint32_t>("image_id");
    for (int k = 0; k < 4; ++k) image.qvec(k) = in.Read<double>("qvec");
    for (int k = 0; k < 3; ++k) image.tvec(k) = in.Read<double>("tvec");
    if (!image.qvec.allFinite() || !image.tvec.allFinite() || image.qvec.norm() == 0) {
      in.Fail(Str("image ", image.image_id, " has an invalid pose"));
    }
    image.qvec = NormalizeQuaternion(image.qvec);
    image.camera_id = in.Read<uint32_t>("camera_id");
    image.name = in.ReadCString("the image name");
    if (image.name.empty()) in.Fail(Str("image ", image.image_id, " has an empty name"));
    const uint64_t num_points2D = in.Read<uint64_t>("the number of points2D");
    in.RequireRecords(num_points2D, kPoint2DBytes, "points2D");
    image.points2D.resize(num_points2D);
    for (auto& point : image.points2D) {
      point.x = in.Read<double>("point2D x");
      point.y = in.Read<double>("point2D y");
      point.point3D_id = in.Read<uint64_t>("point3D_id");
    }
    const image_t id = image.image_id;
    if (!images.emplace(id, std::move(image)).second) in.Fail(Str("duplicate image_id ", id));
  }
  if (in.Remaining() != 0) {
    in.Fail(Str(in.Remaining(), " unexpected trailing bytes after ", num, " images"));
  }
  return images;
}

std::map<point3D_t, Point3D> ReadPoints3DBinary(const std::string& path) {
  return ParsePoints3DBinary(ReadFileBytes(path), path);
}

std::map<point3D_t, Point3D> ParsePoints3DBinary(const std::vector<uint8_t>& bytes, const std::string& path) {
  BinaryReader in(bytes, path);
  const uint64_t num = in.Read<uint64_t>("the number of points3D");
  in.RequireRecords(num, kMinPoint3DBytes, "point3D");
  std::map<point3D_t, Point3D> points;
  for (uint64_t i = 0; i < num; ++i) {
    Point3D point;
    point.point3D_id = in.Read<uint64_t>("point3D_id");
    for (int k = 0; k < 3; ++k) point.xyz(k) = in.Read<double>("xyz");
    for (int k = 0; k < 3; ++k) point.color[k] = in.Read<uint8_t>("rgb");
    point.error = in.Read<double>("error");
    if (!point.xyz.allFinite()) in.Fail(Str("point3D ", point.point3D_id, " is not finite"));
    const uint64_t track_length = in.Read<uint64_t>("track length");
    in.RequireRecords(track_length, kTrackElementBytes, "track element");
    point.track.resize(track_length);
    for (auto& el : point.track) {
      el.image_id = in.Read<uint32_t>("track image_id");
      el.point2D_idx = in.Read<uint32_t>("track point2D_idx");
    }
    const point3D_t id = point.point3D_id;
    if (!points.emplace(id, std::move(point)).second) in.Fail(Str("duplicate point3D_id ", id));
  }
  if (in.Remaining() != 0) {
    in.Fail(Str(in.Remaining(), " unexpected trailing bytes after ", num, " points3D"));
  }
  return points;
}

void WriteSparseModelBinary(const std::string& dir, const SparseModel& model) {
  CreateDirs(dir);
  WriteFileAtomically(JoinPaths(dir, "cameras.bin"), [&](std::ostream& out) {
    WriteBinary<uint64_t>(out, model.cameras.size());
    for (const auto& [id, camera] : model.cameras) {
      WriteBinary<uint32_t>(out, id);
      WriteBinary<int32_t>(out, camera.model_id);
      WriteBinary<uint64_t>(out, camera.width);
      WriteBinary<uint64_t>(out, camera.height);
      for (double p : camera.params) WriteBinary<double>(out, p);
    }
  });
  WriteFileAtomically(JoinPaths(dir, "images.bin"), [&](std::ostream& out) {
    WriteBinary<uint64_t>(out, model.images.size());
    for (const auto& [id, image] : model.images) {
      WriteBinary<uint32_t>(out, id);
      const Eigen::Vector4d q = NormalizeQuaternion(image.qvec);
      for (int k = 0; k < 4; ++k) WriteBinary<double>(out, q(k));
      for (int k = 0; k < 3; ++k) WriteBinary<double>(out, image.tvec(k));
      WriteBinary<uint32_t>(out, image.camera_id);
      out.write(image.name.c_str(), static_cast<std::streamsize>(image.name.size() + 1));
      WriteBinary<uint64_t>(out, image.points2D.size());
      for (const auto& p : image.points2D) {
        WriteBinary<double>(out, p.x);
        WriteBinary<double>(out, p.y);
        WriteBinary<uint64_t>(out, p.point3D_id);
      }
    }
  });
  WriteFileAtomically(JoinPaths(dir, "points3D.bin"), [&](std::ostream& out) {
    WriteBinary<uint64_t>(out, model.points3D.size());
    for (const auto& [id, point] : model.points3D) {
      WriteBinary<uint64_t>(out, id);
      for (int k = 0; k < 3; ++k) WriteBinary<double>(out, point.xyz(k));
      for (int k = 0; k < 3; ++k) WriteBinary<uint8_t>(out, point.color[k]);
      WriteBinary<double>(out, point.error);
      WriteBinary<uint64_t>(out, point.track.size());
      for (const auto& el : point.track) {
        WriteBinary<uint32_t>(out, el.image_id);
        WriteBinary<uint32_t>(out, el.point2D_idx);
      }
    }
  });
}

// ---- Text -------------------------------------------------------------------

std::map<camera_t, Camera> ReadCamerasText(const std::string& path) {
  const std::vector<std::string> lines = ReadTextLines(path);
  std::map<camera_t, Camera> cameras;
  for (size_t i = 0; i < lines.size(); ++i) {
    const std::string line = Trim(lines[i]);
    if (!IsDataLine(line)) continue;
    const TextParser parse(path, i + 1);
    const std::vector<std::string> t = SplitWhitespace(line);
    if (t.size() < 4) parse.Fail("expected CAMERA_ID MODEL WIDTH HEIGHT PARAMS...");
    Camera camera;
    camera.camera_id = parse.UInt(t[0], "CAMERA_ID", kMaxU32);
    const CameraModelInfo* model = FindCameraModel(t[1]);
    if (model == nullptr) parse.Fail(Str("unknown camera model '", t[1], "'"));
    camera.model_id = model->id;
    camera.width = parse.UInt(t[2], "WIDTH", kMaxU64);
    camera.height = parse.UInt(t[3], "HEIGHT", kMaxU64);
    for (size_t k = 4; k < t.size(); ++k) camera.params.push_back(parse.Double(t[k], "parameter"));
    CheckCameraParams(camera, Str(path, ":", i + 1));
    if (!cameras.emplace(camera.camera_id, camera).second) {
      parse.Fail(Str("duplicate CAMERA_ID ", camera.camera_id));
    }
  }
  return cameras;
}

std::map<image_t, Image> ReadImagesText(const std::string& path) {
  const std::vector<std::string> lines = ReadTextLines(path);
  std::map<image_t, Image> images;
  for (size_t i = 0; i < lines.size(); ++i) {
    const std::string line = Trim(lines[i]);
    if (!IsDataLine(line)) continue;
    const TextParser parse(path, i + 1);
    const std::vector<std::string> t = SplitWhitespace(line);
    if (t.size() < 10) parse.Fail("expected IMAGE_ID QW QX QY QZ TX TY TZ CAMERA_ID NAME");
    Image image;
    image.image_id = parse.UInt(t[0], "IMAGE_ID", kMaxU32);
    for (int k = 0; k < 4; ++k) image.qvec(k) = parse.Double(t[1 + k], "quaternion component");
    for (int k = 0; k < 3; ++k) image.tvec(k) = parse.Double(t[5 + k], "translation component");
    if (image.qvec.norm() == 0) parse.Fail("zero quaternion");
    image.qvec = NormalizeQuaternion(image.qvec);
    image.camera_id = parse.UInt(t[8], "CAMERA_ID", kMaxU32);
    image.name = t[9];
    for (size_t k = 10; k < t.size(); ++k) image.name += " " + t[k];
    // The POINTS2D line must follow immediately; it may be empty.
    if (i + 1 >= lines.size()) {
      parse.Fail(Str("image ", image.image_id, " '", image.name,
                     "' has no POINTS2D line (it must exist, empty if there are no points)"));
    }
    ++i;
    const TextParser parse2(path, i + 1);
    const std::vector<std::string> p = SplitWhitespace(Trim(lines[i]));
    if (p.size() % 3 != 0) {
      parse2.Fail(Str("POINTS2D of image ", image.image_id, " has ", p.size(),
                      " values, not a multiple of 3 (X Y POINT3D_ID)"));
    }
    image.points2D.resize(p.size() / 3);
    for (size_t k = 0; k < image.points2D.size(); ++k) {
      Point2D& point = image.points2D[k];
      point.x = parse2.Double(p[3 * k], "point2D X");
      point.y = parse2.Double(p[3 * k + 1], "point2D Y");
      const std::string& id = p[3 * k + 2];
      point.point3D_id = id == "-1" ? kInvalidPoint3DId : parse2.UInt(id, "POINT3D_ID", kMaxU64);
    }
    if (!images.emplace(image.image_id, std::move(image)).second) {
      parse.Fail("duplicate IMAGE_ID");
    }
  }
  return images;
}

std::map<point3D_t, Point3D> ReadPoints3DText(const std::string& path) {
  const std::vector<std::string> lines = ReadTextLines(path);
  std::map<point3D_t, Point3D> points;
  for (size_t i = 0; i < lines.size(); ++i) {
    const std::string line = Trim(lines[i]);
    if (!IsDataLine(line)) continue;
    const TextParser parse(path, i + 1);
    const std::vector<std::string> t = SplitWhitespace(line);
    if (t.size() < 8 || (t.size() - 8) % 2 != 0) {
      parse.Fail("expected POINT3D_ID X Y Z R G B ERROR followed by (IMAGE_ID POINT2D_IDX) pairs");
    }
    Point3D point;
    point.point3D_id = parse.UInt(t[0], "POINT3D_ID", kMaxU64);
    for (int k = 0; k < 3; ++k) point.xyz(k) = parse.Double(t[1 + k], "coordinate");
    for (int k = 0; k < 3; ++k) point.color[k] = static_cast<uint8_t>(parse.UInt(t[4 + k], "colour", 255));
    point.error = parse.Double(t[7], "ERROR");
    for (size_t k = 8; k < t.size(); k += 2) {
      point.track.push_back({static_cast<image_t>(parse.UInt(t[k], "IMAGE_ID", kMaxU32)),
                             static_cast<point2D_t>(parse.UInt(t[k + 1], "POINT2D_IDX", kMaxU32))});
    }
    const point3D_t id = point.point3D_id;
    if (!points.emplace(id, std::move(point)).second) parse.Fail("duplicate POINT3D_ID");
  }
  return points;
}

void WriteSparseModelText(const std::string& dir, const SparseModel& model) {
  CreateDirs(dir);
  WriteFileAtomically(
      JoinPaths(dir, "cameras.txt"),
      [&](std::ostream& out) {
        out << "# Camera list with one line of data per camera:\n"
            << "#   CAMERA_ID, MODEL, WIDTH, HEIGHT, PARAMS[]\n"
            << "# Number of cameras: " << model.cameras.size() << "\n";
        for (const auto& [id, camera] : model.cameras) {
          TextWriter line;
          line << id << " " << camera.ModelName() << " " << camera.width << " " << camera.height;
          for (double p : camera.params) line << " " << p;
          out << line.str() << "\n";
        }
      },
      /*binary=*/false);
  WriteFileAtomically(
      JoinPaths(dir, "images.txt"),
      [&](std::ostream& out) {
        out << "# Image list with two lines of data per image:\n"
            << "#   IMAGE_ID, QW, QX, QY, QZ, TX, TY, TZ, CAMERA_ID, NAME\n"
            << "#   POINTS2D[] as (X, Y, POINT3D_ID)\n"
            << "# Number of images: " << model.images.size()
            << ", mean observations per image: " << FormatMean(model.MeanObservationsPerImage())
            << "\n";
        for (const auto& [id, image] : model.images) {
          const Eigen::Vector4d q = NormalizeQuaternion(image.qvec);
          TextWriter line;
          line << id << " " << q(0) << " " << q(1) << " " << q(2) << " " << q(3) << " "
               << image.tvec(0) << " " << image.tvec(1) << " " << image.tvec(2) << " "
               << image.camera_id << " " << image.name;
          out << line.str() << "\n";
          TextWriter points;
          for (size_t k = 0; k < image.points2D.size(); ++k) {
            const Point2D& p = image.points2D[k];
            if (k > 0) points << " ";
            points << p.x << " " << p.y << " ";
            if (p.HasPoint3D()) {
              points << p.point3D_id;
            } else {
              points << -1;
            }
          }
          out << points.str() << "\n";
        }
      },
      /*binary=*/false);
  WriteFileAtomically(
      JoinPaths(dir, "points3D.txt"),
      [&](std::ostream& out) {
        out << "# 3D point list with one line of data per point:\n"
            << "#   POINT3D_ID, X, Y, Z, R, G, B, ERROR, TRACK[] as (IMAGE_ID, POINT2D_IDX)\n"
            << "# Number of points: " << model.points3D.size()
            << ", mean track length: " << FormatMean(model.MeanTrackLength()) << "\n";
        for (const auto& [id, point] : model.points3D) {
          TextWriter line;
          line << id << " " << point.xyz(0) << " " << point.xyz(1) << " " << point.xyz(2) << " "
               << int(point.color[0]) << " " << int(point.color[1]) << " " << int(point.color[2])
               << " " << point.error;
          // COLMAP keeps the separator after ERROR when the track is empty.
          if (point.track.empty()) line << " ";
          for (const auto& el : point.track) line << " " << el.image_id << " " << el.point2D_idx;
          out << line.str() << "\n";
        }
      },
      /*binary=*/false);
}

// ---- Folders ----------------------------------------------------------------

SparseModel ReadSparseModelBinary(const std::string& dir) {
  SparseModel model;
  model.cameras = ReadCamerasBinary(JoinPaths(dir, "cameras.bin"));
  model.images = ReadImagesBinary(JoinPaths(dir, "images.bin"));
  model.points3D = ReadPoints3DBinary(JoinPaths(dir, "points3D.bin"));
  return model;
}

SparseModel ReadSparseModelText(const std::string& dir) {
  SparseModel model;
  model.cameras = ReadCamerasText(JoinPaths(dir, "cameras.txt"));
  model.images = ReadImagesText(JoinPaths(dir, "images.txt"));
  model.points3D = ReadPoints3DText(JoinPaths(dir, "points3D.txt"));
  return model;
}

SparseModel ReadSparseModel(const std::string& dir) {
  if (!DirExists(dir)) ThrowInputError(dir, "sparse model folder does not exist");
  auto has_all = [&](const char* ext) {
    return FileExists(JoinPaths(dir, Str("cameras", ext))) &&
           FileExists(JoinPaths(dir, Str("images", ext))) &&
           FileExists(JoinPaths(dir, Str("points3D", ext)));
  };
  SparseModel model;
  if (has_all(".bin")) {
    model = ReadSparseModelBinary(dir);
  } else if (has_all(".txt")) {
    model = ReadSparseModelText(dir);
  } else {
    ThrowInputError(dir, "needs cameras, images and points3D, all three as .bin or all three as "
                         ".txt (rigs/frames files are not needed)");
  }
  ValidateSparseModel(model, dir);
  return model;
}

bool IsSafeImageName(const std::string& name) {
  if (name.empty() || name.front() == '/') return false;
  for (const std::string& part : Split(name, '/')) {
    if (part == "..") return false;
  }
  return true;
}

int ValidateSparseModel(const SparseModel& model, const std::string& dir) {
  for (const auto& [id, camera] : model.cameras) CheckCameraParams(camera, dir);
  for (const auto& [id, image] : model.images) {
    if (!IsSafeImageName(image.name)) {
      const std::string file = JoinPaths(dir, FileExists(JoinPaths(dir, "images.bin")) ? "images.bin" : "images.txt");
      ThrowInputError(file, Str("image ", id, " is named '", image.name,
                                "': absolute names and '..' components are refused, since the maps of an "
                                "image are written under its name inside the workspace"));
    }
    if (model.cameras.count(image.camera_id) == 0) {
      ThrowInputError(dir, Str("image ", id, " '", image.name, "' refers to camera ",
                               image.camera_id, ", which is not in the cameras file"));
    }
  }
  int num_warnings = 0;
  for (const auto& [id, point] : model.points3D) {
    for (const auto& el : point.track) {
      const auto it = model.images.find(el.image_id);
      if (it == model.images.end()) {
        ThrowInputError(dir, Str("point3D ", id, " has a track element for image ", el.image_id,
                                 ", which is not in the images file"));
      }
      if (el.point2D_idx >= it->second.points2D.size()) ++num_warnings;
    }
  }
  if (num_warnings > 0) {
    LOG(WARNING) << dir << ": " << num_warnings
                 << " track elements point past their image's points2D (accepted, as COLMAP does)";
  }
  return num_warnings;
}

}  // namespace wtmvs::bridge
