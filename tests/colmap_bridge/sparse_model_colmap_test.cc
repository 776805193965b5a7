// Our sparse-model files against the real `colmap model_converter`.
#include <algorithm>
#include <set>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "colmap_bridge/file_utils.h"
#include "colmap_bridge/sparse_model.h"
#include "tests/testing/testing.h"

namespace wtmvs::bridge {
namespace {

void Convert(const std::string& in, const std::string& out, const char* type) {
  CreateDirs(out);
  std::string log;
  const int rc = testing::RunCommand(testing::ColmapBinary() + " model_converter --input_path " +
                                         in + " --output_path " + out + " --output_type " + type,
                                     &log);
  ASSERT_EQ(rc, 0) << log;
}

std::multiset<std::string> LineSet(const std::string& path) {
  const auto lines = ReadTextLines(path);
  return std::multiset<std::string>(lines.begin(), lines.end());
}

// Every camera model COLMAP 3.8 knows (ids 0-10), several images, tracks.
SparseModel Colmap38Model(bool single_camera) {
  SparseModel model = testing::MakeGridModel(4, 30);
  model.images.at(2).qvec = RotationMatrixToQuaternion(
      Eigen::AngleAxisd(0.2, Eigen::Vector3d::UnitY()).toRotationMatrix());
  model.images.at(4).name = "sub/img3.png";
  if (!single_camera) {
    for (const auto& info : CameraModels()) {
      if (info.id > 10) continue;
      Camera camera;
      camera.camera_id = static_cast<camera_t>(10 + info.id);
      camera.model_id = info.id;
      camera.width = 320;
      camera.height = 240;
      for (int p = 0; p < info.num_params; ++p) camera.params.push_back(100.0 / (p + 3));
      model.cameras.emplace(camera.camera_id, camera);
    }
  }
  return model;
}

TEST(SparseModelColmap, TextToBinaryGivesByteIdenticalCameras) {
  WTMVS_REQUIRE_COLMAP_OR_SKIP();
  const std::string dir = testing::CreateTestDir();
  const SparseModel model = Colmap38Model(/*single_camera=*/true);
  WriteSparseModelText(dir + "/ours_txt", model);
  WriteSparseModelBinary(dir + "/ours_bin", model);
  Convert(dir + "/ours_txt", dir + "/colmap_bin", "BIN");
  EXPECT_EQ(testing::ReadBytes(dir + "/ours_bin/cameras.bin"),
            testing::ReadBytes(dir + "/colmap_bin/cameras.bin"));
  // images.bin/points3D.bin: same records, COLMAP 3.8 orders them by hash.
  EXPECT_EQ(testing::ReadBytes(dir + "/ours_bin/images.bin").size(),
            testing::ReadBytes(dir + "/colmap_bin/images.bin").size());
  const SparseModel back = ReadSparseModelBinary(dir + "/colmap_bin");
  ASSERT_EQ(back.images.size(), model.images.size());
  for (const auto& [id, image] : model.images) {
    EXPECT_EQ(back.images.at(id).name, image.name);
    EXPECT_TRUE(back.images.at(id).qvec.isApprox(image.qvec, 1e-15));
    EXPECT_EQ(back.images.at(id).points2D.size(), image.points2D.size());
  }
  ASSERT_EQ(back.points3D.size(), model.points3D.size());
  for (const auto& [id, point] : model.points3D) {
    EXPECT_EQ(back.points3D.at(id).xyz, point.xyz);
    EXPECT_EQ(back.points3D.at(id).track.size(), point.track.size());
  }
}

TEST(SparseModelColmap, BinaryToTextGivesTheSameLines) {
  WTMVS_REQUIRE_COLMAP_OR_SKIP();
  const std::string dir = testing::CreateTestDir();
  const SparseModel model = Colmap38Model(/*single_camera=*/false);
  WriteSparseModelBinary(dir + "/ours_bin", model);
  WriteSparseModelText(dir + "/ours_txt", model);
  Convert(dir + "/ours_bin", dir + "/colmap_txt", "TXT");
  for (const char* file : {"cameras.txt", "images.txt", "points3D.txt"}) {
    EXPECT_EQ(LineSet(dir + "/ours_txt/" + file), LineSet(dir + "/colmap_txt/" + file)) << file;
  }
  // And back: COLMAP's text read by us equals the model.
  const SparseModel back = ReadSparseModelText(dir + "/colmap_txt");
  EXPECT_EQ(back.cameras.size(), model.cameras.size());
  for (const auto& [id, camera] : model.cameras) EXPECT_EQ(back.cameras.at(id).params, camera.params);
}

TEST(SparseModelColmap, TextToBinaryToTextIsStable) {
  WTMVS_REQUIRE_COLMAP_OR_SKIP();
  const std::string dir = testing::CreateTestDir();
  WriteSparseModelText(dir + "/a", Colmap38Model(false));
  Convert(dir + "/a", dir + "/b", "BIN");
  Convert(dir + "/b", dir + "/c", "TXT");
  for (const char* file : {"cameras.txt", "images.txt", "points3D.txt"}) {
    EXPECT_EQ(LineSet(dir + "/a/" + file), LineSet(dir + "/c/" + file)) << file;
  }
}

}  // namespace
}  // namespace wtmvs::bridge
