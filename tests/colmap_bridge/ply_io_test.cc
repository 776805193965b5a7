#include "colmap_bridge/ply_io.h"

#include <cmath>

#include <gtest/gtest.h>

#include "colmap_bridge/errors.h"
#include "tests/testing/testing.h"

namespace wtmvs::bridge {
namespace {

TEST(PlyIo, ColmapLayoutRoundTrip) {
  const std::string dir = testing::CreateTestDir();
  std::vector<PlyPoint> points(3);
  for (int i = 0; i < 3; ++i) {
    points[i].xyz = Eigen::Vector3f(i, 2 * i, -i);
    points[i].normal = Eigen::Vector3f(0, 0, -1);
    points[i].color = {static_cast<uint8_t>(i), 2, 250};
  }
  WritePly(dir + "/p.ply", points);
  const std::vector<uint8_t> bytes = testing::ReadBytes(dir + "/p.ply");
  const std::string header(bytes.begin(), bytes.end() - 3 * 27);
  EXPECT_EQ(header.substr(header.size() - 11), "end_header\n");  // 27 bytes a vertex
  const auto back = ReadPly(dir + "/p.ply");
  ASSERT_EQ(back.size(), 3u);
  EXPECT_EQ(back[2].xyz, points[2].xyz);
  EXPECT_EQ(back[1].normal, points[1].normal);
  EXPECT_EQ(back[2].color, points[2].color);
  testing::WriteBytes(dir + "/cut.ply", std::vector<uint8_t>(bytes.begin(), bytes.end() - 5));
  EXPECT_THROW(ReadPly(dir + "/cut.ply"), InputError);
  testing::WriteBytes(dir + "/txt.ply", {'p', 'l', 'y', '\n', 'f', 'o', 'r', 'm', 'a', 't', ' ', 'a', 's', 'c', 'i', 'i',
                                          '\n', 'e', 'n', 'd', '_', 'h', 'e', 'a', 'd', 'e', 'r', '\n'});
  EXPECT_THROW(ReadPly(dir + "/txt.ply"), InputError);
}

TEST(PlyIo, MalformedHeadersAndValuesAreInputErrors) {
  const std::string xyz = "property float x\nproperty float y\nproperty float z\n";
  auto cloud = [&](const std::string& count, const std::string& props, const std::vector<float>& values) {
    const std::string header = "ply\nformat binary_little_endian 1.0\nelement vertex " + count + "\n" + props +
                               "end_header\n";
    std::vector<uint8_t> bytes(header.begin(), header.end());
    const auto* p = reinterpret_cast<const uint8_t*>(values.data());
    bytes.insert(bytes.end(), p, p + 4 * values.size());
    return bytes;
  };
  EXPECT_EQ(ParsePly(cloud("1", xyz, {1, 2, 3}), "a.ply").size(), 1u);
  // A count that is not a number, one beyond the reader's bound (its byte
  // size would overflow), more vertices than the data holds, a list whose
  // count runs past the data, a list of floats as counts, a NaN coordinate.
  std::vector<uint8_t> long_list = cloud("1", xyz + "property list uchar int idx\n", {1, 2, 3});
  long_list.push_back(9);  // 9 ints announced, none follow
  for (const auto& bad : {cloud("x", xyz, {1, 2, 3}), cloud("768614336404564651", xyz, {1, 2, 3}),
                          cloud("2", xyz, {1, 2, 3}), long_list,
                          cloud("1", xyz + "property list float int idx\n", {1, 2, 3, 0}),
                          cloud("1", xyz, {1, std::nanf(""), 3})}) {
    try {
      ParsePly(bad, "bad.ply");
      ADD_FAILURE() << "accepted a malformed PLY";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("bad.ply"), std::string::npos) << e.what();
    }
  }
}

// OpenMVS's DensifyPointCloud layout: float32 x, y, z, uint8 colour, float32
// normal, then a per-point list of view indices (variable length).
TEST(PlyIo, ListPropertiesAreSkippedAndDoubleCoordinatesRead) {
  const std::string header =
      "ply\nformat binary_little_endian 1.0\nelement vertex 2\nproperty float32 x\nproperty float32 y\n"
      "property float32 z\nproperty uint8 red\nproperty uint8 green\nproperty uint8 blue\nproperty float32 nx\n"
      "property float32 ny\nproperty float32 nz\nproperty list uint8 uint32 view_indices\nend_header\n";
  std::vector<uint8_t> bytes(header.begin(), header.end());
  auto put = [&](const void* p, size_t n) {
    const auto* b = static_cast<const uint8_t*>(p);
    bytes.insert(bytes.end(), b, b + n);
  };
  for (int i = 0; i < 2; ++i) {
    const float xyz[3] = {1.f + i, 2.f, 3.f}, normal[3] = {0.f, 1.f, 0.f};
    const uint8_t rgb[3] = {10, 20, static_cast<uint8_t>(30 + i)};
    const uint8_t n = i == 0 ? 3 : 1;
    const uint32_t views[3] = {4, 5, 6};
    put(xyz, 12);
    put(rgb, 3);
    put(normal, 12);
    put(&n, 1);
    put(views, 4 * n);
  }
  const auto points = ParsePly(bytes, "openmvs.ply");
  ASSERT_EQ(points.size(), 2u);
  EXPECT_EQ(points[1].xyz, Eigen::Vector3f(2, 2, 3));
  EXPECT_EQ(points[1].normal, Eigen::Vector3f(0, 1, 0));
  EXPECT_EQ(points[1].color[2], 31);
  bytes.pop_back();  // the second point's list one byte short
  EXPECT_THROW(ParsePly(bytes, "openmvs.ply"), InputError);

  const std::string dheader =
      "ply\nformat binary_little_endian 1.0\nelement vertex 1\nproperty double x\nproperty double y\n"
      "property double z\nend_header\n";
  std::vector<uint8_t> dbytes(dheader.begin(), dheader.end());
  const double dxyz[3] = {0.5, -1.25, 7};
  const auto* b = reinterpret_cast<const uint8_t*>(dxyz);
  dbytes.insert(dbytes.end(), b, b + 24);
  EXPECT_EQ(ParsePly(dbytes, "d.ply")[0].xyz, Eigen::Vector3f(0.5f, -1.25f, 7.f));
}

}  // namespace
}  // namespace wtmvs::bridge
