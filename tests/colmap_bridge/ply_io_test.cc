#include "colmap_bridge/ply_io.h"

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

}  // namespace
}  // namespace wtmvs::bridge
