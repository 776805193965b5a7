// Fuzzes the three binary sparse-model parsers. The first input byte selects
// the parser (cameras, images, points3D).
#include <sstream>

#include "colmap_bridge/binary_io.h"
#include "colmap_bridge/sparse_model.h"
#include "tests/fuzz/fuzz_target.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  const std::vector<uint8_t> bytes(data + 1, data + size);
  wtmvs::fuzz::RejectingInputErrors([&] {
    switch (data[0] % 3) {
      case 0: wtmvs::bridge::ParseCamerasBinary(bytes, "cameras.bin"); break;
      case 1: wtmvs::bridge::ParseImagesBinary(bytes, "images.bin"); break;
      default: wtmvs::bridge::ParsePoints3DBinary(bytes, "points3D.bin"); break;
    }
  });
  return 0;
}

namespace wtmvs::fuzz {

namespace {

template <typename T>
void Put(std::string* s, T v) {
  s->append(reinterpret_cast<const char*>(&v), sizeof(T));
}

std::vector<uint8_t> WithSelector(uint8_t selector, const std::string& body) {
  std::vector<uint8_t> out{selector};
  out.insert(out.end(), body.begin(), body.end());
  return out;
}

}  // namespace

std::vector<std::vector<uint8_t>> FuzzSeeds() {
  std::string cameras;
  Put<uint64_t>(&cameras, 2);
  for (uint32_t id : {1u, 2u}) {
    Put<uint32_t>(&cameras, id);
    Put<int32_t>(&cameras, id == 1 ? 1 : 4);  // PINHOLE, OPENCV
    Put<uint64_t>(&cameras, 640);
    Put<uint64_t>(&cameras, 480);
    for (int p = 0; p < (id == 1 ? 4 : 8); ++p) Put<double>(&cameras, 100.0 + p);
  }
  std::string images;
  Put<uint64_t>(&images, 1);
  Put<uint32_t>(&images, 1);
  for (double v : {1.0, 0.0, 0.0, 0.0, 0.1, 0.2, 0.3}) Put<double>(&images, v);
  Put<uint32_t>(&images, 1);
  images += std::string("sub/a.png") + '\0';
  Put<uint64_t>(&images, 2);
  for (int k = 0; k < 2; ++k) {
    Put<double>(&images, 10.5 + k);
    Put<double>(&images, 20.5);
    Put<uint64_t>(&images, k == 0 ? 1 : ~uint64_t{0});
  }
  std::string points;
  Put<uint64_t>(&points, 1);
  Put<uint64_t>(&points, 1);
  for (double v : {1.0, 2.0, 3.0}) Put<double>(&points, v);
  for (uint8_t c : {10, 20, 30}) Put<uint8_t>(&points, c);
  Put<double>(&points, 0.5);
  Put<uint64_t>(&points, 2);
  for (uint32_t v : {1u, 0u, 2u, 0u}) Put<uint32_t>(&points, v);
  return {WithSelector(0, cameras), WithSelector(1, images), WithSelector(2, points)};
}

}  // namespace wtmvs::fuzz
