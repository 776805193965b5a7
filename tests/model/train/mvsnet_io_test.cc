#include "model/train/mvsnet_io.h"

#include <cstring>
#include <fstream>

#include <gtest/gtest.h>

#include "colmap_bridge/errors.h"
#include "colmap_bridge/file_utils.h"
#include "tests/testing/testing.h"

namespace wtmvs::train {
namespace {

TEST(Pfm, RoundTripAndBottomToTopRows) {
  const std::string dir = testing::CreateTestDir();
  bridge::Mat mat(3, 2, 1);
  for (int i = 0; i < 6; ++i) mat.data[i] = static_cast<float>(i);  // row 0: 0 1 2, row 1: 3 4 5
  WritePfm(dir + "/d.pfm", mat);
  const std::vector<uint8_t> bytes = testing::ReadBytes(dir + "/d.pfm");
  const std::string header = "Pf\n3 2\n-1\n";
  ASSERT_EQ(bytes.size(), header.size() + 24);
  float first;
  std::memcpy(&first, bytes.data() + header.size(), 4);
  EXPECT_EQ(first, 3.f);  // the file starts with the bottom row
  EXPECT_EQ(ReadPfm(dir + "/d.pfm").data, mat.data);
  testing::WriteBytes(dir + "/bad.pfm", std::vector<uint8_t>(bytes.begin(), bytes.end() - 4));
  EXPECT_THROW(ReadPfm(dir + "/bad.pfm"), bridge::InputError);
  // A bad header number is named with the line it is on.
  const std::string bad_height = "Pf\n3\nx\n-1\n";
  try {
    ParsePfm(std::vector<uint8_t>(bad_height.begin(), bad_height.end()), "h.pfm");
    ADD_FAILURE() << "accepted a PFM height of 'x'";
  } catch (const bridge::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("line 3: invalid PFM height 'x'"), std::string::npos) << e.what();
  }
}

TEST(MvsnetCamera, DepthLineByFieldCount) {
  const std::string dir = testing::CreateTestDir();
  const std::string base =
      "extrinsic\n1 0 0 0.5\n0 1 0 0\n0 0 1 0\n0 0 0 1\n\nintrinsic\n361.54 0 82.9\n0 361.54 66.38\n0 0 1\n\n";
  std::ofstream(dir + "/dtu.txt") << base << "425.0 2.5\n";
  std::ofstream(dir + "/bmvs.txt") << base << "1.5 0.01 128 2.77\n";
  std::ofstream(dir + "/three.txt") << base << "2 0.5 5\n";
  const MvsnetCamera dtu = ReadMvsnetCamera(dir + "/dtu.txt");
  EXPECT_DOUBLE_EQ(dtu.depth_max, 425 + 2.5 * 191);
  EXPECT_DOUBLE_EQ(dtu.extrinsic(0, 3), 0.5);
  EXPECT_DOUBLE_EQ(dtu.intrinsic(1, 2), 66.38);
  EXPECT_DOUBLE_EQ(ReadMvsnetCamera(dir + "/bmvs.txt").depth_max, 2.77);
  EXPECT_DOUBLE_EQ(ReadMvsnetCamera(dir + "/three.txt").depth_max, 4);
  WriteMvsnetCamera(dir + "/out.txt", dtu);
  EXPECT_NEAR(ReadMvsnetCamera(dir + "/out.txt").depth_max, dtu.depth_max, 1e-6);
  std::ofstream(dir + "/bad.txt") << "extrinsic\n1 0 0\n";
  EXPECT_THROW(ReadMvsnetCamera(dir + "/bad.txt"), bridge::InputError);
}

TEST(MvsnetCamera, ABadNumberIsNamedWithItsLine) {
  const std::string head = "extrinsic\n1 0 0 0.5\n0 1 0 0\n0 0 1 0\n0 0 0 1\n\nintrinsic\n";
  for (const std::string& bad : {head + "361 0 82\n0 nan 66\n0 0 1\n\n425 2.5\n",
                                 head + "361 0 82\n0 361 66\n0 0 1\n\n425 2.5 1e999\n"}) {
    try {
      ParseMvsnetCamera(bridge::Split(bad, '\n'), "cam.txt");
      ADD_FAILURE() << "accepted " << bad;
    } catch (const bridge::InputError& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find("cam.txt"), std::string::npos) << what;
      EXPECT_NE(what.find("line "), std::string::npos) << what;
    }
  }
  // A depth count that is not a count.
  EXPECT_THROW(ParseMvsnetCamera(bridge::Split(head + "361 0 82\n0 361 66\n0 0 1\n\n425 2.5 1e9\n", '\n'), "c"),
               bridge::InputError);
}

TEST(PairFile, Parses) {
  const std::string dir = testing::CreateTestDir();
  std::ofstream(dir + "/pair.txt") << "2\n0\n2 1 3.5 5 1.0\n1\n1 0 2.0\n";
  const auto pairs = ReadPairFile(dir + "/pair.txt");
  ASSERT_EQ(pairs.size(), 2u);
  EXPECT_EQ(pairs[0].srcs, std::vector<int>({1, 5}));
  EXPECT_EQ(pairs[1].ref, 1);
  std::ofstream(dir + "/short.txt") << "2\n0\n2 1 3.5\n";
  EXPECT_THROW(ReadPairFile(dir + "/short.txt"), bridge::InputError);
  // Ids must be integers in range: 1e300 used to be cast to int (undefined).
  for (const std::string bad : {"1\n1e300\n1 1 2.0\n", "1\n0\n1 -1 2.0\n", "1\n0\n1 1.5 2.0\n", "1\n0\n1 1 inf\n"}) {
    EXPECT_THROW(ParsePairFile(bridge::Split(bad, '\n'), "pair.txt"), bridge::InputError) << bad;
  }
}

}  // namespace
}  // namespace wtmvs::train
