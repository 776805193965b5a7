// Real COLMAP SfM (CPU) on synthesized images: our reader must read what the
// mapper and the undistorter write, binary and text alike.
#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "colmap_bridge/file_utils.h"
#include "colmap_bridge/mvs_camera.h"
#include "colmap_bridge/view_selection.h"
#include "colmap_bridge/workspace.h"
#include "model/synth/synth_workspace.h"
#include "tests/testing/testing.h"

namespace wtmvs {
namespace {

void Colmap(const std::string& args) {
  std::string log;
  ASSERT_EQ(testing::RunCommand(testing::ColmapBinary() + " " + args, &log), 0) << args << "\n" << log;
}

TEST(ColmapMapper, ReconstructionOfSynthesizedImagesReadsBack) {
  WTMVS_REQUIRE_COLMAP_OR_SKIP();
  const std::string dir = testing::CreateTestDir();
  synth::SynthOptions options;
  options.num_images = 8;
  options.width = 320;
  options.height = 240;
  options.arc_deg = 70;
  options.num_points = 0;
  const synth::SynthResult gt = synth::SynthesizeWorkspace(dir + "/gt", options);

  Colmap("feature_extractor --database_path " + dir + "/db.db --image_path " + dir +
         "/gt/images --ImageReader.single_camera 1 --ImageReader.camera_model PINHOLE"
         " --SiftExtraction.use_gpu 0 --SiftExtraction.num_threads 2");
  Colmap("exhaustive_matcher --database_path " + dir + "/db.db --SiftMatching.use_gpu 0"
         " --SiftMatching.num_threads 2");
  bridge::CreateDirs(dir + "/sparse");
  Colmap("mapper --database_path " + dir + "/db.db --image_path " + dir + "/gt/images" +
         " --output_path " + dir + "/sparse --Mapper.num_threads 2");
  const bridge::SparseModel model = bridge::ReadSparseModel(dir + "/sparse/0");
  ASSERT_GE(model.images.size(), 6u) << "the mapper registered too few synthesized views";
  EXPECT_GT(model.points3D.size(), 200u);

  // Registered camera centres agree with GT up to a similarity.
  Eigen::Matrix3Xd src(3, model.images.size()), dst(3, model.images.size());
  int k = 0;
  for (const auto& [id, image] : model.images) {
    const int index = std::stoi(image.name.substr(5, 3));
    src.col(k) = image.ProjectionCenter();
    dst.col(k) = gt.cameras[index].Center();
    ++k;
  }
  const Eigen::Matrix4d T = Eigen::umeyama(src, dst, true);
  double max_err = 0;
  for (int i = 0; i < k; ++i) {
    max_err = std::max(max_err, ((T * src.col(i).homogeneous()).head<3>() - dst.col(i)).norm());
  }
  EXPECT_LT(max_err, 0.02 * options.radius);

  // Text form of the same model (converted by COLMAP) reads back identically.
  bridge::CreateDirs(dir + "/txt");
  Colmap("model_converter --input_path " + dir + "/sparse/0 --output_path " + dir +
         "/txt --output_type TXT");
  const bridge::SparseModel text = bridge::ReadSparseModelText(dir + "/txt");
  ASSERT_EQ(text.images.size(), model.images.size());
  for (const auto& [id, image] : model.images) {
    const bridge::Image& other = text.images.at(id);
    EXPECT_TRUE(other.qvec.isApprox(image.qvec, 1e-15));
    EXPECT_TRUE(other.tvec.isApprox(image.tvec, 1e-15));
    ASSERT_EQ(other.points2D.size(), image.points2D.size());
  }
  ASSERT_EQ(text.points3D.size(), model.points3D.size());
  for (const auto& [id, point] : model.points3D) {
    const bridge::Point3D& other = text.points3D.at(id);
    EXPECT_TRUE(other.xyz.isApprox(point.xyz, 1e-15));
    ASSERT_EQ(other.track.size(), point.track.size());
    for (size_t t = 0; t < point.track.size(); ++t) {
      EXPECT_EQ(other.track[t].image_id, point.track[t].image_id);
      EXPECT_EQ(other.track[t].point2D_idx, point.track[t].point2D_idx);
    }
  }

  // The undistorter's workspace is one our bridge accepts as is.
  Colmap("image_undistorter --image_path " + dir + "/gt/images --input_path " + dir +
         "/sparse/0 --output_path " + dir + "/dense --output_type COLMAP");
  const bridge::Workspace ws(dir + "/dense");
  ws.CheckImagesExist();
  const auto specs = bridge::ReadPatchMatchConfig(ws.PatchMatchConfigPath());
  EXPECT_EQ(specs.size(), model.images.size());
  EXPECT_EQ(specs[0].num_auto, 20);
  const auto views = bridge::SelectSourceViews(ws.Model(), bridge::ViewSelectionOptions(), &specs,
                                               ws.PatchMatchConfigPath());
  EXPECT_EQ(views.size(), model.images.size());
  const auto ranges =
      bridge::ComputeDepthRanges(ws.Model(), bridge::DepthRangeOptions(), ws.SparseDir());
  for (const auto& [id, image] : ws.Model().images) {
    EXPECT_NO_THROW(bridge::MakeMvsCamera(ws.Model().cameras.at(image.camera_id), image, ws.SparseDir()));
    EXPECT_EQ(ranges.at(id).origin, "track points");
  }
  EXPECT_EQ(ws.ReadCheckedFusionConfig().size(), model.images.size());
}

}  // namespace
}  // namespace wtmvs
