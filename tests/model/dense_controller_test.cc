#include "model/dense_controller.h"

#include <algorithm>
#include <cmath>
#include <filesystem>

#include <gtest/gtest.h>

#include "colmap_bridge/errors.h"
#include "colmap_bridge/file_utils.h"
#include "colmap_bridge/image_io.h"
#include "colmap_bridge/mat_io.h"
#include "colmap_bridge/mvs_camera.h"
#include "colmap_bridge/sparse_model.h"
#include "colmap_bridge/workspace.h"
#include "model/checkpoint.h"
#include "model/synth/synth_workspace.h"
#include "model/wtmvsnet.h"
#include "tests/testing/testing.h"

namespace wtmvs::model {
namespace {

using bridge::InputType;

struct Fixture {
  std::string dir, ws, checkpoint;
  std::vector<std::string> names;
};

Fixture Make() {
  Fixture f;
  f.dir = testing::CreateTestDir();
  f.ws = f.dir + "/ws";
  synth::SynthOptions options;
  options.num_images = 5;
  options.width = 96;
  options.height = 64;
  options.num_points = 800;
  f.names = synth::SynthesizeWorkspace(f.ws, options).names;
  torch::manual_seed(0);
  WtMvsNet net(WtMvsNetOptions::Tiny());
  f.checkpoint = f.dir + "/tiny.ckpt";
  SaveCheckpoint(f.checkpoint, *net, WtMvsNetOptions::Tiny());
  return f;
}

DenseOptions Options(const Fixture& f) {
  DenseOptions options;
  options.workspace_path = f.ws;
  options.checkpoint = f.checkpoint;
  options.min_confidence = 0;
  options.views.num_src_images = 2;
  options.num_threads = 2;
  options.fusion = "none";
  return options;
}

// COLMAP's contract for every depth/normal pair dense writes: a unit normal
// facing the camera wherever depth > 0, (0, 0, 0) wherever depth is 0.
TEST(Dense, EveryWrittenNormalMapKeepsColmapsContract) {
  const Fixture f = Make();
  RunDense(Options(f));
  const bridge::Workspace ws(f.ws);
  int checked = 0;
  long long with_depth = 0;
  for (const std::string& name : f.names) {
    for (const InputType type : {InputType::kPhotometric, InputType::kGeometric}) {
      const bridge::DepthNormal maps = bridge::ReadDepthAndNormal(ws.DepthMapPath(name, type), ws.NormalMapPath(name, type));
      const bridge::Mat& depth = maps.depth;
      const bridge::Mat& normal = maps.normal;
      const bridge::MvsCamera camera =
          bridge::MakeMvsCamera(ws.Model().cameras.at(1), ws.Model().images.at(ws.Model().ImageIdByName(name, "")),
                                f.ws)
              .Rescaled(depth.width, depth.height);
      for (int r = 0; r < depth.height; ++r) {
        for (int c = 0; c < depth.width; ++c) {
          const Eigen::Vector3d n(normal.At(r, c, 0), normal.At(r, c, 1), normal.At(r, c, 2));
          if (!(depth.At(r, c) > 0)) {
            ASSERT_EQ(n, Eigen::Vector3d::Zero()) << name;
            continue;
          }
          ++with_depth;
          ASSERT_NEAR(n.norm(), 1.0, 1e-5) << name << " " << r << "," << c;
          ASSERT_LE(n.dot(camera.K.inverse() * Eigen::Vector3d(c, r, 1)), 0) << name << " " << r << "," << c;
        }
      }
      ++checked;
    }
  }
  EXPECT_EQ(checked, 10);
  EXPECT_GT(with_depth, 10000);
}

TEST(Dense, WritesColmapMapsAndResumes) {
  const Fixture f = Make();
  const DenseSummary first = RunDense(Options(f));
  EXPECT_EQ(first.processed.size(), 5u);
  EXPECT_EQ(first.filtered.size(), 5u);
  const bridge::Workspace ws(f.ws);
  for (const auto& name : f.names) {
    for (InputType type : {InputType::kPhotometric, InputType::kGeometric}) {
      const bridge::DepthNormal maps = bridge::ReadDepthAndNormal(ws.DepthMapPath(name, type), ws.NormalMapPath(name, type));
      EXPECT_EQ(maps.depth.width, 96);
      EXPECT_EQ(maps.depth.height, 64);
    }
    EXPECT_EQ(bridge::ReadMat(ws.ConfidenceMapPath(name), bridge::MapKind::kConfidence).width, 96);
  }
  EXPECT_EQ(ws.ReadCheckedFusionConfig(), f.names);

  const auto before = testing::ReadBytes(ws.DepthMapPath(f.names[2], InputType::kPhotometric));
  const DenseSummary again = RunDense(Options(f));
  EXPECT_TRUE(again.processed.empty());
  EXPECT_EQ(again.skipped.size(), 5u);
  // A lost output (e.g. a killed run) is recomputed identically.
  std::filesystem::remove(ws.DepthMapPath(f.names[2], InputType::kPhotometric));
  const DenseSummary resumed = RunDense(Options(f));
  EXPECT_EQ(resumed.processed, std::vector<std::string>({f.names[2]}));
  EXPECT_EQ(testing::ReadBytes(ws.DepthMapPath(f.names[2], InputType::kPhotometric)), before);
}

TEST(Dense, ShardsAndSubsetsSplitTheWork) {
  const Fixture f = Make();
  DenseOptions options = Options(f);
  options.num_shards = 2;
  options.shard_index = 1;
  const DenseSummary shard1 = RunDense(options);
  EXPECT_EQ(shard1.processed, std::vector<std::string>({f.names[1], f.names[3]}));
  // Shard 0 afterwards; a final run refilters shard 1's images, whose sources are now complete.
  options.shard_index = 0;
  EXPECT_EQ(RunDense(options).processed.size(), 3u);
  options.num_shards = 1;
  const DenseSummary final_run = RunDense(options);
  EXPECT_TRUE(final_run.processed.empty());
  EXPECT_NE(std::find(final_run.filtered.begin(), final_run.filtered.end(), f.names[1]), final_run.filtered.end());
  options = Options(f);
  options.overwrite = true;
  options.image_names = {f.names[4]};
  EXPECT_EQ(RunDense(options).processed, std::vector<std::string>({f.names[4]}));
  options.image_names = {"nope.png"};
  EXPECT_THROW(RunDense(options), bridge::InputError);
}

// Adaptation changes the maps, keeps its weights in the workspace, and a
// later run (resume, another shard) reuses them instead of adapting again,
// unless they were adapted under other options.
TEST(Dense, AdaptationWritesAndReusesItsWeights) {
  const Fixture f = Make();
  const bridge::Workspace ws(f.ws);
  RunDense(Options(f));
  const bridge::Mat plain = bridge::ReadMat(ws.DepthMapPath(f.names[0], InputType::kPhotometric), bridge::MapKind::kDepth);
  DenseOptions options = Options(f);
  options.overwrite = true;
  options.adapt.num_steps = 3;
  options.adapt.learning_rate = 1e-3;
  RunDense(options);
  const std::string adapted = ws.StereoDir() + "/wtmvs_adapted.ckpt";
  ASSERT_TRUE(bridge::FileExists(adapted));
  const bridge::Mat first = bridge::ReadMat(ws.DepthMapPath(f.names[0], InputType::kPhotometric), bridge::MapKind::kDepth);
  EXPECT_NE(first.data, plain.data);
  const auto written = std::filesystem::last_write_time(adapted);
  // Resume: one map missing; the saved weights give the same map again.
  std::filesystem::remove(ws.DepthMapPath(f.names[0], InputType::kPhotometric));
  options.overwrite = false;
  RunDense(options);
  EXPECT_EQ(std::filesystem::last_write_time(adapted), written);
  const bridge::Mat again = bridge::ReadMat(ws.DepthMapPath(f.names[0], InputType::kPhotometric), bridge::MapKind::kDepth);
  EXPECT_EQ(again.data, first.data);
  // Other adaptation options (or another base checkpoint): the saved weights are stale and adapted again.
  std::filesystem::remove(ws.DepthMapPath(f.names[0], InputType::kPhotometric));
  options.adapt.learning_rate = 3e-3;
  RunDense(options);
  EXPECT_NE(std::filesystem::last_write_time(adapted), written);
  const bridge::Mat other = bridge::ReadMat(ws.DepthMapPath(f.names[0], InputType::kPhotometric), bridge::MapKind::kDepth);
  EXPECT_NE(other.data, first.data);
  const std::string key = bridge::JoinPaths(ws.StereoDir(), "wtmvs_adapted.ckpt.key");
  ASSERT_TRUE(bridge::FileExists(key));
  EXPECT_NE(bridge::ReadTextLines(key).at(4).find("adapt_learning_rate 0.003"), std::string::npos);
  options.adapt.crop_height = 48;
  EXPECT_THROW(RunDense(options), std::invalid_argument);
}

// Self-training learns from the depth the geometric filter keeps: with a
// filter that keeps nothing there is nothing to learn (photometric weight 0,
// the maps stay the network's own), with one that keeps every pixel the maps
// change; the filter's settings are part of the adapted weights' key.
TEST(Dense, SelfTrainingLearnsFromTheGeometricFiltersLabels) {
  const Fixture f = Make();
  const bridge::Workspace ws(f.ws);
  const auto photometric = [&] {
    return bridge::ReadMat(ws.DepthMapPath(f.names[0], InputType::kPhotometric), bridge::MapKind::kDepth).data;
  };
  RunDense(Options(f));
  const std::vector<float> plain = photometric();
  DenseOptions options = Options(f);
  options.overwrite = true;
  options.adapt.num_steps = 3;
  options.adapt.learning_rate = 1e-3;
  options.adapt.photometric_weight = 0;
  options.adapt.pseudo_label_rounds = 1;
  options.geometric.max_reproj_error = 1e-9;  // nothing agrees this well
  options.geometric.max_relative_depth_error = 1e-9;
  RunDense(options);
  EXPECT_EQ(photometric(), plain);
  options.geometric.max_reproj_error = 1e9;  // everything agrees
  options.geometric.max_relative_depth_error = 1e9;
  RunDense(options);
  EXPECT_NE(photometric(), plain);
  const std::vector<std::string> key = bridge::ReadTextLines(ws.StereoDir() + "/wtmvs_adapted.ckpt.key");
  const auto has = [&](const std::string& text) {
    return std::any_of(key.begin(), key.end(), [&](const std::string& l) { return l.find(text) != std::string::npos; });
  };
  EXPECT_TRUE(has("adapt_pseudo_label_rounds 1"));
  EXPECT_TRUE(has("filter 1000000000 1000000000"));
}

// Share of the synthesizer's GT pixels (DIR/gt/depth_maps) of `name` whose
// photometric depth is within 1 % of it.
double ShareWithinOnePercent(const Fixture& f, const std::string& name, InputType type) {
  const bridge::Workspace ws(f.ws);
  const bridge::Mat depth = bridge::ReadMat(ws.DepthMapPath(name, type), bridge::MapKind::kDepth);
  const bridge::Mat gt = bridge::ReadMat(f.ws + "/gt/depth_maps/" + name + ".bin", bridge::MapKind::kDepth);
  EXPECT_TRUE(depth.SameSize(gt));
  long long n = 0, ok = 0;
  for (size_t k = 0; k < gt.data.size(); ++k) {
    if (!(gt.data[k] > 0)) continue;
    ++n;
    ok += depth.data[k] > 0 && std::abs(depth.data[k] - gt.data[k]) <= 0.01 * gt.data[k];
  }
  return static_cast<double>(ok) / std::max<long long>(1, n);
}

// The refinement (WTMVS.refine_iterations) starts from the untrained test
// network's depth and ends near the truth; with refine_init random it does
// without the network; it keeps COLMAP's normal contract (first test).
TEST(Dense, RefinementMovesTheNetworksDepthToTheTruth) {
  const Fixture f = Make();
  DenseOptions options = Options(f);
  options.refine.num_iterations = 0;  // the network alone
  RunDense(options);
  const double network = ShareWithinOnePercent(f, f.names[2], InputType::kPhotometric);
  options.overwrite = true;
  options.refine.num_iterations = 3;
  RunDense(options);
  const double refined = ShareWithinOnePercent(f, f.names[2], InputType::kPhotometric);
  EXPECT_GT(refined, network + 0.2) << network;
  options.refine.init = "random";
  RunDense(options);
  EXPECT_GT(ShareWithinOnePercent(f, f.names[2], InputType::kPhotometric), network + 0.2);
  options.refine.window_radius = 0;
  EXPECT_THROW(RunDense(options), std::invalid_argument);
}

// The geometric pass (WTMVS.refine_geometric_iterations) refines each
// photometric map against its sources' before the geometric filter: more
// of the geometric map within 1 % of the truth than the filter alone keeps
// (after 3 photometric sweeps from the untrained test network); the
// photometric maps are left as they were.
TEST(Dense, GeometricPassRaisesTheConsistentShare) {
  const Fixture f = Make();
  DenseOptions options = Options(f);
  options.refine.num_iterations = 3;
  options.refine.geometric_iterations = 0;
  RunDense(options);
  const double filtered = ShareWithinOnePercent(f, f.names[2], InputType::kGeometric);
  const bridge::Workspace ws(f.ws);
  const std::vector<float> photometric =
      bridge::ReadMat(ws.DepthMapPath(f.names[2], InputType::kPhotometric), bridge::MapKind::kDepth).data;
  for (const std::string& name : f.names) std::filesystem::remove(ws.DepthMapPath(name, InputType::kGeometric));
  options.refine.geometric_iterations = 2;
  const DenseSummary summary = RunDense(options);
  EXPECT_TRUE(summary.processed.empty());  // the photometric maps are reused
  EXPECT_EQ(summary.filtered.size(), f.names.size());
  const double refined = ShareWithinOnePercent(f, f.names[2], InputType::kGeometric);
  EXPECT_GT(refined, filtered + 0.025) << filtered;  // measured 26.3 -> 31.5 %
  EXPECT_EQ(bridge::ReadMat(ws.DepthMapPath(f.names[2], InputType::kPhotometric), bridge::MapKind::kDepth).data,
            photometric);
}

// The occlusion fill (WTMVS.occlusion_fill) only adds depth to the
// geometric maps: every pixel the filter kept keeps its depth, some it
// left empty get one. "auto" leaves references with two sources alone.
TEST(Dense, OcclusionFillOnlyAddsDepthToTheGeometricMaps) {
  const Fixture f = Make();
  DenseOptions options = Options(f);  // 2 sources per reference
  options.refine.num_iterations = 1;
  options.refine.geometric_iterations = 0;
  options.occlusion_fill = "0";
  RunDense(options);
  const bridge::Workspace ws(f.ws);
  const auto geometric = [&](const std::string& name) {
    return bridge::ReadMat(ws.DepthMapPath(name, InputType::kGeometric), bridge::MapKind::kDepth);
  };
  std::vector<bridge::Mat> filtered;
  for (const std::string& name : f.names) filtered.push_back(geometric(name));
  options.overwrite = true;
  options.occlusion_fill = "auto";
  RunDense(options);
  for (size_t i = 0; i < f.names.size(); ++i) EXPECT_EQ(geometric(f.names[i]).data, filtered[i].data) << f.names[i];
  options.occlusion_fill = "1";
  options.occlusion_fill_options.min_run = 1;  // the untrained test network's maps are sparse
  RunDense(options);
  size_t added = 0;
  for (size_t i = 0; i < f.names.size(); ++i) {
    const bridge::Mat filled = geometric(f.names[i]);
    ASSERT_TRUE(filled.SameSize(filtered[i]));
    for (size_t k = 0; k < filled.data.size(); ++k) {
      if (filtered[i].data[k] > 0) {
        ASSERT_EQ(filled.data[k], filtered[i].data[k]) << f.names[i] << " pixel " << k;
      } else {
        added += filled.data[k] > 0;
      }
    }
  }
  EXPECT_GT(added, 0u);
  options.occlusion_fill = "yes";
  EXPECT_THROW(RunDense(options), std::invalid_argument);
}

// The workspace with every image and camera turned a quarter clockwise
// (a camera rolled 90 deg): RgbImage planes and the sparse model rewritten.
void WriteRolledWorkspace(const std::string& from, const std::string& to) {
  const bridge::Workspace source(from);
  bridge::SparseModel model = source.Model();
  std::filesystem::create_directories(to + "/images");
  std::filesystem::create_directories(to + "/sparse");
  std::filesystem::create_directories(to + "/stereo");
  for (auto& [id, image] : model.images) {
    const bridge::RgbImage in = bridge::ReadRgbImage(source.ImagePath(image.name));
    bridge::RgbImage out{in.height, in.width, std::vector<float>(in.data.size())};
    // Clockwise: pixel (row, col) of the rolled image is (height - 1 - col, row) of the original.
    for (int c = 0; c < 3; ++c) {
      for (int r = 0; r < out.height; ++r) {
        for (int q = 0; q < out.width; ++q) {
          out.data[(c * out.height + r) * out.width + q] = in.data[(c * in.height + (in.height - 1 - q)) * in.width + r];
        }
      }
    }
    bridge::WriteRgbImage(to + "/images/" + image.name, out);
    bridge::Camera& camera = model.cameras.at(image.camera_id);
    // Three quarter turns counter-clockwise are one clockwise.
    const bridge::MvsCamera rolled =
        bridge::MakeMvsCamera(source.Model().cameras.at(image.camera_id), image, from).QuarterTurned().QuarterTurned().QuarterTurned();
    image.qvec = bridge::RotationMatrixToQuaternion(rolled.R);
    image.tvec = rolled.t;
    camera.width = rolled.width;
    camera.height = rolled.height;
    camera.params = {rolled.K(0, 0), rolled.K(1, 1), rolled.K(0, 2), rolled.K(1, 2)};
    for (bridge::Point2D& p : image.points2D) p = {in.height - p.y, p.x, p.point3D_id};
  }
  bridge::WriteSparseModelBinary(to + "/sparse", model);
}

// A rolled capture goes through the network in the original orientation
// (WTMVS.orientation auto), so its maps are the original maps rolled; with
// orientation none they are not.
TEST(Dense, RolledCamerasAreTurnedForTheNetworkAndTheirMapsBack) {
  const Fixture f = Make();
  ASSERT_EQ(bridge::Workspace(f.ws).Model().cameras.at(1).ModelName(), "PINHOLE");
  const std::string rolled_ws = f.dir + "/rolled";
  WriteRolledWorkspace(f.ws, rolled_ws);
  DenseOptions options = Options(f);
  options.refine.num_iterations = 0;  // the network's maps (the refinement's random draws are per pixel)
  options.refine.geometric_iterations = 0;
  RunDense(options);
  options.workspace_path = rolled_ws;
  RunDense(options);
  auto read = [&](const std::string& ws, const std::string& name) {
    return bridge::ReadMat(bridge::Workspace(ws).DepthMapPath(name, InputType::kPhotometric), bridge::MapKind::kDepth);
  };
  for (const std::string& name : f.names) {
    const bridge::Mat original = read(f.ws, name), rolled = read(rolled_ws, name);
    ASSERT_EQ(rolled.width, original.height);
    ASSERT_EQ(rolled.height, original.width);
    double max_rel = 0;
    for (int r = 0; r < rolled.height; ++r) {
      for (int c = 0; c < rolled.width; ++c) {
        const double a = rolled.At(r, c), b = original.At(original.height - 1 - c, r);
        max_rel = std::max(max_rel, std::abs(a - b) / std::max(1e-6, std::abs(b)));
      }
    }
    EXPECT_LT(max_rel, 1e-3) << name;
  }
  options.orientation = "none";
  options.overwrite = true;
  RunDense(options);
  const bridge::Mat unturned = read(rolled_ws, f.names[0]), original = read(f.ws, f.names[0]);
  double diff = 0;
  for (int r = 0; r < unturned.height; ++r) {
    for (int c = 0; c < unturned.width; ++c) diff += std::abs(unturned.At(r, c) - original.At(original.height - 1 - c, r));
  }
  EXPECT_GT(diff / (unturned.width * unturned.height), 1e-3);
  options.orientation = "sideways";
  EXPECT_THROW(RunDense(options), std::invalid_argument);
}

TEST(Dense, BadInputIsAClearError) {
  const Fixture f = Make();
  DenseOptions options = Options(f);
  options.checkpoint = f.dir + "/missing.ckpt";
  EXPECT_THROW(RunDense(options), bridge::InputError);
  options = Options(f);
  options.shard_index = 2;
  options.num_shards = 2;
  EXPECT_THROW(RunDense(options), std::invalid_argument);
  options = Options(f);
  std::filesystem::remove(f.ws + "/images/" + f.names[0]);
  EXPECT_THROW(RunDense(options), bridge::InputError);
}

TEST(Dense, ColmapStereoFusionAcceptsTheOutput) {
  WTMVS_REQUIRE_COLMAP_OR_SKIP();
  const Fixture f = Make();
  DenseOptions options = Options(f);
  options.fusion = "colmap";
  options.stereo_fusion.min_num_pixels = 2;
  const DenseSummary summary = RunDense(options);
  EXPECT_GE(summary.fused_points, 0);  // random weights: any count, but COLMAP must run and report
  EXPECT_TRUE(bridge::FileExists(f.ws + "/fused.ply"));
  options.fusion = "sometimes";
  EXPECT_THROW(RunDense(options), std::invalid_argument);
}

}  // namespace
}  // namespace wtmvs::model
