#include "colmap_bridge/image_io.h"

#include <fstream>

#include <gtest/gtest.h>

#include "colmap_bridge/errors.h"
#include "tests/testing/testing.h"

namespace wtmvs::bridge {
namespace {

RgbImage Gradient(int w, int h) {
  RgbImage image;
  image.width = w;
  image.height = h;
  image.data.resize(3 * w * h);
  for (int c = 0; c < 3; ++c)
    for (int r = 0; r < h; ++r)
      for (int x = 0; x < w; ++x)
        image.data[(c * h + r) * w + x] = (c == 0 ? x / float(w) : c == 1 ? r / float(h) : 0.5f);
  return image;
}

TEST(ImageIo, WriteReadKeepsChannelOrder) {
  const std::string dir = testing::CreateTestDir();
  WriteRgbImage(dir + "/a.png", Gradient(40, 30));
  const RgbImage back = ReadRgbImage(dir + "/a.png");
  ASSERT_EQ(back.width, 40);
  ASSERT_EQ(back.height, 30);
  const size_t plane = 40 * 30;
  EXPECT_NEAR(back.data[39], 39 / 40.f, 1 / 255.f);              // R grows with x
  EXPECT_NEAR(back.data[plane + 29 * 40], 29 / 30.f, 1 / 255.f);  // G grows with y
  EXPECT_NEAR(back.data[2 * plane], 0.5f, 1 / 255.f);
}

TEST(ImageIo, BadImagesAreClearErrors) {
  const std::string dir = testing::CreateTestDir();
  EXPECT_THROW(ReadRgbImage(dir + "/missing.png"), InputError);
  std::ofstream(dir + "/garbage.png") << "not a png";
  try {
    ReadRgbImage(dir + "/garbage.png");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.path(), dir + "/garbage.png");
    EXPECT_NE(std::string(e.what()).find("cannot be decoded"), std::string::npos);
  }
}

TEST(ImageIo, NetworkSize) {
  int w = 0, h = 0;
  NetworkSizeOptions options;
  options.size_multiple = 32;
  ComputeNetworkSize(640, 512, options, &w, &h);
  EXPECT_EQ(w, 640);
  EXPECT_EQ(h, 512);
  ComputeNetworkSize(1600, 1200, options, &w, &h);  // no cap: rounded only
  EXPECT_EQ(w, 1600);
  EXPECT_EQ(h, 1216);
  options.max_image_size = 1152;
  ComputeNetworkSize(1600, 1200, options, &w, &h);  // scale 0.72 -> 1152 x 864
  EXPECT_EQ(w, 1152);
  EXPECT_EQ(h, 864);
  ComputeNetworkSize(100, 130, options, &w, &h);
  EXPECT_EQ(w, 96);
  EXPECT_EQ(h, 128);
  ComputeNetworkSize(10, 10, options, &w, &h);
  EXPECT_EQ(w, 32);
  options.size_multiple = 0;
  EXPECT_THROW(ComputeNetworkSize(10, 10, options, &w, &h), std::invalid_argument);
}

TEST(ImageIo, LoadNetworkInputScalesCameraPerAxis) {
  const std::string dir = testing::CreateTestDir();
  WriteRgbImage(dir + "/a.png", Gradient(100, 130));
  MvsCamera camera;
  camera.width = 100;
  camera.height = 130;
  camera.K << 90, 0, 50, 0, 95, 65, 0, 0, 1;
  NetworkSizeOptions options;
  const NetworkInput input = LoadNetworkInput(dir + "/a.png", camera, options);
  EXPECT_EQ(input.image.width, 96);
  EXPECT_EQ(input.image.height, 128);
  EXPECT_DOUBLE_EQ(input.camera.K(0, 0), 90 * 0.96);
  EXPECT_DOUBLE_EQ(input.camera.K(1, 2), 65 * 128.0 / 130.0);
  camera.width = 101;
  EXPECT_THROW(LoadNetworkInput(dir + "/a.png", camera, options), InputError);
}

}  // namespace
}  // namespace wtmvs::bridge
