#include "colmap_bridge/mat_io.h"

#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>

#include <gtest/gtest.h>

#include "colmap_bridge/errors.h"
#include "tests/testing/testing.h"

namespace wtmvs::bridge {
namespace {

void ExpectError(const std::string& path, MapKind kind, const std::string& needle) {
  try {
    ReadMat(path, kind);
    ADD_FAILURE() << "no error, expected '" << needle << "'";
  } catch (const InputError& e) {
    EXPECT_EQ(e.path(), path);
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
  }
}

TEST(MatIo, LayoutIsColmapsPlanarFormat) {
  const std::string dir = testing::CreateTestDir();
  Mat mat(4, 2, 3);
  for (int c = 0; c < 3; ++c)
    for (int r = 0; r < 2; ++r)
      for (int x = 0; x < 4; ++x) mat.At(r, x, c) = 100.f * c + 10.f * r + x;
  WriteMat(dir + "/n.bin", mat, MapKind::kNormal);
  const std::vector<uint8_t> bytes = testing::ReadBytes(dir + "/n.bin");
  ASSERT_EQ(bytes.size(), 6u + 4 * 24);
  EXPECT_EQ(std::string(bytes.begin(), bytes.begin() + 6), "4&2&3&");
  float v[24];
  std::memcpy(v, bytes.data() + 6, sizeof(v));
  EXPECT_EQ(v[0], 0.f);     // (r0, c0, ch0)
  EXPECT_EQ(v[5], 11.f);    // (r1, c1, ch0): column fastest, then row
  EXPECT_EQ(v[8], 100.f);   // first element of plane 1
  EXPECT_EQ(v[23], 213.f);  // (r1, c3, ch2)
  const Mat back = ReadMat(dir + "/n.bin", MapKind::kNormal);
  EXPECT_EQ(back.data, mat.data);
}

TEST(MatIo, ColmapFileSizeExample) {
  const std::string dir = testing::CreateTestDir();
  WriteMat(dir + "/d.bin", Mat(64, 48, 1, 5.f), MapKind::kDepth);
  EXPECT_EQ(testing::ReadBytes(dir + "/d.bin").size(), 12296u);
}

TEST(MatIo, RejectsBadFiles) {
  const std::string dir = testing::CreateTestDir();
  const std::string path = dir + "/m.bin";
  WriteMat(path, Mat(8, 4, 1, 1.f));
  std::vector<uint8_t> good = testing::ReadBytes(path);

  testing::WriteBytes(path, std::vector<uint8_t>(good.begin(), good.end() - 3));
  ExpectError(path, MapKind::kDepth, "truncated");
  std::vector<uint8_t> longer = good;
  longer.push_back(0);
  testing::WriteBytes(path, longer);
  ExpectError(path, MapKind::kDepth, "trailing data");
  testing::WriteBytes(path, {'a', 'b', 'c'});
  ExpectError(path, MapKind::kDepth, "invalid depth map header");
  testing::WriteBytes(path, {'0', '&', '4', '&', '1', '&'});
  ExpectError(path, MapKind::kDepth, "invalid size 0x4x1");
  testing::WriteBytes(path, {'9', '9', '9', '9', '9', '9', '9', '9', '9', '9', '9', '&'});
  ExpectError(path, MapKind::kDepth, "too large");
  testing::WriteBytes(path, good);
  ExpectError(path, MapKind::kNormal, "has 1 channels, expected 3");
  ExpectError(dir + "/missing.bin", MapKind::kDepth, "does not exist");

  std::vector<uint8_t> nan = good;
  const float q = std::numeric_limits<float>::quiet_NaN();
  std::memcpy(nan.data() + 6 + 4 * 13, &q, 4);
  testing::WriteBytes(path, nan);
  ExpectError(path, MapKind::kDepth, "non-finite value at row 1, col 5, channel 0");
}

TEST(MatIo, RefusesToWriteInvalidMaps) {
  const std::string dir = testing::CreateTestDir();
  Mat mat(3, 3, 1, 1.f);
  mat.At(1, 1) = std::numeric_limits<float>::infinity();
  EXPECT_THROW(WriteMat(dir + "/d.bin", mat, MapKind::kDepth), InputError);
  EXPECT_THROW(WriteMat(dir + "/n.bin", Mat(3, 3, 1), MapKind::kNormal), InputError);
  EXPECT_FALSE(std::ifstream(dir + "/d.bin").good());
}

TEST(MatIo, DepthAndNormalSizesMustMatch) {
  const std::string dir = testing::CreateTestDir();
  WriteMat(dir + "/d.bin", Mat(8, 4, 1, 1.f), MapKind::kDepth);
  WriteMat(dir + "/n.bin", Mat(8, 5, 3, 0.f), MapKind::kNormal);
  EXPECT_THROW(ReadDepthAndNormal(dir + "/d.bin", dir + "/n.bin"), InputError);
  WriteMat(dir + "/n.bin", Mat(8, 4, 3, 0.f), MapKind::kNormal);
  EXPECT_EQ(ReadDepthAndNormal(dir + "/d.bin", dir + "/n.bin").normal.channels, 3);
}

}  // namespace
}  // namespace wtmvs::bridge
