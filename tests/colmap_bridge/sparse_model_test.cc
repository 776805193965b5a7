#include "colmap_bridge/sparse_model.h"

#include <fstream>

#include <Eigen/Geometry>

#include <gtest/gtest.h>

#include "colmap_bridge/errors.h"
#include "colmap_bridge/file_utils.h"
#include "tests/testing/testing.h"

namespace wtmvs::bridge {
namespace {

// Runs `fn`, expecting an InputError whose message contains `needle` and
// names `path`.
template <typename Fn>
void ExpectInputError(Fn fn, const std::string& path, const std::string& needle) {
  try {
    fn();
    ADD_FAILURE() << "no error for " << path << " (expected '" << needle << "')";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
  }
}

SparseModel ModelWithEveryCameraModel() {
  SparseModel model = testing::MakeGridModel(3, 12);
  for (const auto& info : CameraModels()) {
    Camera camera;
    camera.camera_id = static_cast<camera_t>(100 + info.id);
    camera.model_id = info.id;
    camera.width = 640 + info.id;
    camera.height = 480;
    for (int p = 0; p < info.num_params; ++p) camera.params.push_back(0.1 * (p + 1) + 1.0 / 3.0);
    model.cameras.emplace(camera.camera_id, camera);
  }
  model.images.at(2).camera_id = 104;            // OPENCV
  model.images.at(3).name = "sub/dir/img 3.png";  // subfolders and a space
  return model;
}

void ExpectModelsEqual(const SparseModel& a, const SparseModel& b) {
  ASSERT_EQ(a.cameras.size(), b.cameras.size());
  for (const auto& [id, camera] : a.cameras) {
    const Camera& other = b.cameras.at(id);
    EXPECT_EQ(camera.model_id, other.model_id);
    EXPECT_EQ(camera.width, other.width);
    EXPECT_EQ(camera.height, other.height);
    EXPECT_EQ(camera.params, other.params);
  }
  ASSERT_EQ(a.images.size(), b.images.size());
  for (const auto& [id, image] : a.images) {
    const Image& other = b.images.at(id);
    EXPECT_EQ(image.name, other.name);
    EXPECT_EQ(image.camera_id, other.camera_id);
    EXPECT_EQ(NormalizeQuaternion(image.qvec), other.qvec);
    EXPECT_EQ(image.tvec, other.tvec);
    ASSERT_EQ(image.points2D.size(), other.points2D.size());
    for (size_t k = 0; k < image.points2D.size(); ++k) {
      EXPECT_EQ(image.points2D[k].x, other.points2D[k].x);
      EXPECT_EQ(image.points2D[k].y, other.points2D[k].y);
      EXPECT_EQ(image.points2D[k].point3D_id, other.points2D[k].point3D_id);
    }
  }
  ASSERT_EQ(a.points3D.size(), b.points3D.size());
  for (const auto& [id, point] : a.points3D) {
    const Point3D& other = b.points3D.at(id);
    EXPECT_EQ(point.xyz, other.xyz);
    EXPECT_EQ(point.color, other.color);
    EXPECT_EQ(point.error, other.error);
    ASSERT_EQ(point.track.size(), other.track.size());
    for (size_t k = 0; k < point.track.size(); ++k) {
      EXPECT_EQ(point.track[k].image_id, other.track[k].image_id);
      EXPECT_EQ(point.track[k].point2D_idx, other.track[k].point2D_idx);
    }
  }
}

TEST(SparseModel, BinaryRoundTripIsExact) {
  const std::string dir = testing::CreateTestDir();
  const SparseModel model = ModelWithEveryCameraModel();
  WriteSparseModelBinary(dir, model);
  ExpectModelsEqual(model, ReadSparseModelBinary(dir));
}

TEST(SparseModel, TextRoundTripIsExact) {
  const std::string dir = testing::CreateTestDir();
  SparseModel model = ModelWithEveryCameraModel();
  model.images.at(1).qvec = Eigen::Vector4d(0.9, 0.1, -0.3, 0.2);  // not unit: normalised
  WriteSparseModelText(dir, model);
  ExpectModelsEqual(model, ReadSparseModelText(dir));
}

TEST(SparseModel, PrefersBinaryAndValidates) {
  const std::string dir = testing::CreateTestDir();
  SparseModel model = testing::MakeGridModel();
  WriteSparseModelText(dir, model);
  model.points3D.erase(model.points3D.begin());
  WriteSparseModelBinary(dir, model);
  EXPECT_EQ(ReadSparseModel(dir).points3D.size(), model.points3D.size());
}

TEST(SparseModel, TextLayoutMatchesColmap) {
  const std::string dir = testing::CreateTestDir();
  SparseModel model = testing::MakeGridModel(2, 1);
  model.points3D.at(1).track.clear();
  WriteSparseModelText(dir, model);
  const auto cameras = ReadTextLines(dir + "/cameras.txt");
  EXPECT_EQ(cameras[3], "1 PINHOLE 64 48 60 60 32 24");
  const auto images = ReadTextLines(dir + "/images.txt");
  EXPECT_EQ(images[3], "# Number of images: 2, mean observations per image: 1");
  EXPECT_EQ(images[4], "1 1 0 0 0 -0 0 0 1 img0.png");
  const auto points = ReadTextLines(dir + "/points3D.txt");
  EXPECT_EQ(points[2], "# Number of points: 1, mean track length: 0");
  EXPECT_EQ(points[3], "1 -0.40000000000000002 -0.80000000000000004 5 0 100 200 0.25 ");
}

TEST(SparseModel, RigsAndFramesOfNewColmapAreIgnored) {
  const std::string dir = testing::CreateTestDir();
  WriteSparseModelBinary(dir, testing::MakeGridModel());
  testing::WriteBytes(dir + "/rigs.bin", {1, 2, 3});
  testing::WriteBytes(dir + "/frames.bin", {4, 5});
  EXPECT_EQ(ReadSparseModel(dir).images.size(), 4u);
}

TEST(SparseModel, MissingFilesAreNamed) {
  const std::string dir = testing::CreateTestDir();
  WriteSparseModelBinary(dir, testing::MakeGridModel());
  std::remove((dir + "/points3D.bin").c_str());
  ExpectInputError([&] { ReadSparseModel(dir); }, dir, "all three as .bin");
  ExpectInputError([&] { ReadSparseModel(dir + "/nope"); }, dir + "/nope", "does not exist");
}

class BinaryCorruption : public ::testing::TestWithParam<const char*> {};

TEST_P(BinaryCorruption, TruncationAtEveryLengthIsAnErrorNotACrash) {
  const std::string dir = testing::CreateTestDir();
  WriteSparseModelBinary(dir, ModelWithEveryCameraModel());
  const std::string path = dir + "/" + GetParam();
  const std::vector<uint8_t> bytes = testing::ReadBytes(path);
  for (size_t len = 0; len < bytes.size(); len += 1 + len / 16) {
    testing::WriteBytes(path, std::vector<uint8_t>(bytes.begin(), bytes.begin() + len));
    EXPECT_THROW(ReadSparseModelBinary(dir), InputError) << GetParam() << " truncated to " << len;
  }
  std::vector<uint8_t> extended = bytes;
  extended.push_back(0);
  testing::WriteBytes(path, extended);
  ExpectInputError([&] { ReadSparseModelBinary(dir); }, path, "trailing bytes");
}

TEST_P(BinaryCorruption, GarbageCountFailsWithoutAllocating) {
  const std::string dir = testing::CreateTestDir();
  WriteSparseModelBinary(dir, testing::MakeGridModel());
  const std::string path = dir + "/" + GetParam();
  std::vector<uint8_t> bytes = testing::ReadBytes(path);
  for (int k = 0; k < 8; ++k) bytes[k] = 0xFF;
  testing::WriteBytes(path, bytes);
  ExpectInputError([&] { ReadSparseModelBinary(dir); }, path, "count");
}

INSTANTIATE_TEST_SUITE_P(Files, BinaryCorruption,
                         ::testing::Values("cameras.bin", "images.bin", "points3D.bin"));

TEST(SparseModel, UnknownBinaryCameraModel) {
  const std::string dir = testing::CreateTestDir();
  WriteSparseModelBinary(dir, testing::MakeGridModel());
  std::vector<uint8_t> bytes = testing::ReadBytes(dir + "/cameras.bin");
  bytes[12] = 42;  // model_id of the first camera
  testing::WriteBytes(dir + "/cameras.bin", bytes);
  ExpectInputError([&] { ReadCamerasBinary(dir + "/cameras.bin"); }, dir, "unknown camera model id 42");
}

void WriteText(const std::string& path, const std::string& text) {
  std::ofstream(path) << text;
}

TEST(SparseModel, TextErrorsNameFileAndLine) {
  const std::string dir = testing::CreateTestDir();
  const std::string cams = dir + "/cameras.txt";
  WriteText(cams, "# c\n1 PINHOLE 64 48 60 60 32\n");
  ExpectInputError([&] { ReadCamerasText(cams); }, cams + ":2", "has 3 parameters, expected 4");
  WriteText(cams, "1 PINHOLE_X 64 48 60 60 32 24\n");
  ExpectInputError([&] { ReadCamerasText(cams); }, cams, "line 1: unknown camera model 'PINHOLE_X'");
  WriteText(cams, "1 PINHOLE 64 48 60 sixty 32 24\n");
  ExpectInputError([&] { ReadCamerasText(cams); }, cams, "invalid parameter 'sixty'");
  WriteText(cams, "1 PINHOLE -64 48 60 60 32 24\n");
  ExpectInputError([&] { ReadCamerasText(cams); }, cams, "invalid WIDTH");

  const std::string imgs = dir + "/images.txt";
  WriteText(imgs, "1 1 0 0 0 0 0 0 1 a.png\n\n2 1 0 0 0 0 0 0 1 b.png\n");
  ExpectInputError([&] { ReadImagesText(imgs); }, imgs, "'b.png' has no POINTS2D line");
  WriteText(imgs, "1 1 0 0 0 0 0 0 1 a.png\n1.0 2.0\n");
  ExpectInputError([&] { ReadImagesText(imgs); }, imgs, "line 2: POINTS2D of image 1 has 2 values");
  WriteText(imgs, "1 0 0 0 0 0 0 0 1 a.png\n\n");
  ExpectInputError([&] { ReadImagesText(imgs); }, imgs, "zero quaternion");

  const std::string pts = dir + "/points3D.txt";
  WriteText(pts, "1 0 0 5 1 2 3 0.1 1\n");
  ExpectInputError([&] { ReadPoints3DText(pts); }, pts, "(IMAGE_ID POINT2D_IDX) pairs");
  WriteText(pts, "1 0 0 5 1 2 300 0.1 1 0\n");
  ExpectInputError([&] { ReadPoints3DText(pts); }, pts, "invalid colour '300'");
}

TEST(SparseModel, EmptyPointsLinesWithTracksAreAccepted) {
  const std::string dir = testing::CreateTestDir();
  SparseModel model = testing::MakeGridModel(3, 5);
  for (auto& [id, image] : model.images) image.points2D.clear();
  WriteSparseModelText(dir, model);
  EXPECT_EQ(ValidateSparseModel(ReadSparseModelText(dir), dir), 15);
}

TEST(SparseModel, DanglingReferencesAreErrors) {
  const std::string dir = testing::CreateTestDir();
  SparseModel model = testing::MakeGridModel(3, 5);
  model.images.at(2).camera_id = 9;
  ExpectInputError([&] { ValidateSparseModel(model, dir); }, dir, "refers to camera 9");
  model = testing::MakeGridModel(3, 5);
  model.points3D.at(1).track.push_back({77, 0});
  ExpectInputError([&] { ValidateSparseModel(model, dir); }, dir, "for image 77");
}

TEST(SparseModel, ImageNamesOutsideTheWorkspaceAreRefused) {
  EXPECT_TRUE(IsSafeImageName("a.png"));
  EXPECT_TRUE(IsSafeImageName("sub/dir/a..b.png"));
  EXPECT_FALSE(IsSafeImageName(""));
  EXPECT_FALSE(IsSafeImageName("/abs/a.png"));
  EXPECT_FALSE(IsSafeImageName("../a.png"));
  EXPECT_FALSE(IsSafeImageName("sub/../../a.png"));
  EXPECT_FALSE(IsSafeImageName("sub/.."));
  const std::string dir = testing::CreateTestDir();
  for (const std::string name : {"../../outside_000.png", "/tmp/x.png"}) {
    SparseModel model = testing::MakeGridModel(3, 5);
    model.images.at(2).name = name;
    WriteSparseModelText(dir, model);
    ExpectInputError([&] { ReadSparseModel(dir); }, dir + "/images.txt", "'" + name + "'");
    WriteSparseModelBinary(dir, model);
    ExpectInputError([&] { ReadSparseModel(dir); }, dir + "/images.bin", "'" + name + "'");
    for (const char* f : {"cameras.bin", "images.bin", "points3D.bin"}) std::remove((dir + "/" + f).c_str());
  }
}

TEST(SparseModel, GeometryHelpers) {
  Image image;
  const Eigen::Matrix3d R = Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  image.qvec = RotationMatrixToQuaternion(R);
  image.tvec = Eigen::Vector3d(1, -2, 3);
  EXPECT_TRUE(image.RotationMatrix().isApprox(R, 1e-12));
  EXPECT_TRUE((R * image.ProjectionCenter() + image.tvec).isZero(1e-12));
}

}  // namespace
}  // namespace wtmvs::bridge
