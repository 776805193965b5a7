// COLMAP sparse models (cameras, images, points3D) in the binary and text
// formats of COLMAP 3.8 and current COLMAP. rigs.* and frames.* of COLMAP
// 3.12+ are ignored: images.* carries the full world-to-camera pose.
//
// Conventions (as COLMAP): qvec = (w, x, y, z) Hamilton quaternion of R_cw,
// X_cam = R * X_world + t; points2D use the SfM pixel convention, the top-left
// image corner at (0, 0). Containers are ordered by id, so our output is
// deterministic (COLMAP 3.8 writes in hash-map order).
#pragma once

#include <array>
#include <cstdint>
#include <limits>
#include <map>
#include <string>
#include <vector>

#include <Eigen/Dense>

#include "colmap_bridge/camera_models.h"

namespace wtmvs::bridge {

using camera_t = uint32_t;
using image_t = uint32_t;
using point2D_t = uint32_t;
using point3D_t = uint64_t;
inline constexpr point3D_t kInvalidPoint3DId = std::numeric_limits<point3D_t>::max();

struct Camera {
  camera_t camera_id = 0;
  int model_id = 1;
  uint64_t width = 0;
  uint64_t height = 0;
  std::vector<double> params;

  const CameraModelInfo& Model() const;  // throws std::logic_error if unknown
  std::string ModelName() const { return Model().name; }
};

struct Point2D {
  double x = 0;
  double y = 0;
  point3D_t point3D_id = kInvalidPoint3DId;
  bool HasPoint3D() const { return point3D_id != kInvalidPoint3DId; }
};

struct Image {
  image_t image_id = 0;
  Eigen::Vector4d qvec = Eigen::Vector4d(1, 0, 0, 0);  // w, x, y, z
  Eigen::Vector3d tvec = Eigen::Vector3d::Zero();
  camera_t camera_id = 0;
  std::string name;
  std::vector<Point2D> points2D;

  Eigen::Matrix3d RotationMatrix() const;   // R_cw from the normalised qvec
  Eigen::Vector3d ProjectionCenter() const;  // -R^T t
};

struct TrackElement {
  image_t image_id = 0;
  point2D_t point2D_idx = 0;
};

struct Point3D {
  point3D_t point3D_id = 0;
  Eigen::Vector3d xyz = Eigen::Vector3d::Zero();
  std::array<uint8_t, 3> color = {0, 0, 0};
  double error = -1;
  std::vector<TrackElement> track;
};

struct SparseModel {
  std::map<camera_t, Camera> cameras;
  std::map<image_t, Image> images;
  std::map<point3D_t, Point3D> points3D;

  // Image id by name, nullptr-free: throws InputError(source, ...) if absent.
  image_t ImageIdByName(const std::string& name, const std::string& source) const;
  // Mean number of points2D with a 3D point per image, as COLMAP prints it.
  double MeanObservationsPerImage() const;
  double MeanTrackLength() const;
};

// Normalises a quaternion to unit length (COLMAP does this on read and write).
Eigen::Vector4d NormalizeQuaternion(const Eigen::Vector4d& qvec);
Eigen::Matrix3d QuaternionToRotationMatrix(const Eigen::Vector4d& qvec);
Eigen::Vector4d RotationMatrixToQuaternion(const Eigen::Matrix3d& R);

// Single files. Every reader validates syntax, counts and parameter numbers and
// throws InputError naming the file (and line or byte offset).
std::map<camera_t, Camera> ReadCamerasBinary(const std::string& path);
std::map<image_t, Image> ReadImagesBinary(const std::string& path);
std::map<point3D_t, Point3D> ReadPoints3DBinary(const std::string& path);
// The binary parsers on in-memory bytes; `path` names the source in errors.
std::map<camera_t, Camera> ParseCamerasBinary(const std::vector<uint8_t>& bytes,
                                              const std::string& path);
std::map<image_t, Image> ParseImagesBinary(const std::vector<uint8_t>& bytes,
                                           const std::string& path);
std::map<point3D_t, Point3D> ParsePoints3DBinary(const std::vector<uint8_t>& bytes,
                                                 const std::string& path);
std::map<camera_t, Camera> ReadCamerasText(const std::string& path);
std::map<image_t, Image> ReadImagesText(const std::string& path);
std::map<point3D_t, Point3D> ReadPoints3DText(const std::string& path);

// Whole models in a folder. ReadSparseModel prefers the three .bin files and
// falls back to the three .txt files, like COLMAP; a partial set is an error.
// Cross references are checked by ValidateSparseModel.
SparseModel ReadSparseModel(const std::string& dir);
SparseModel ReadSparseModelBinary(const std::string& dir);
SparseModel ReadSparseModelText(const std::string& dir);

// Written atomically (temporary name + rename), in COLMAP's exact layout.
void WriteSparseModelBinary(const std::string& dir, const SparseModel& model);
void WriteSparseModelText(const std::string& dir, const SparseModel& model);

// Checks that every image's camera exists, that parameter counts match the
// model, that image names stay inside the workspace (IsSafeImageName) and
// that every track element names an existing image. Track indices
// beyond an image's points2D are tolerated (COLMAP 3.8 does not cross-check
// them either) and counted in the returned number of warnings.
int ValidateSparseModel(const SparseModel& model, const std::string& dir);

// False for an empty or absolute image name and for one with a '..'
// component: such names would put an image's maps outside the workspace.
bool IsSafeImageName(const std::string& name);

}  // namespace wtmvs::bridge
