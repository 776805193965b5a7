// Fuzzes the PFM depth-map reader (MVSNet-layout training data).
#include <cmath>
#include <cstring>
#include <string>

#include "model/train/mvsnet_io.h"
#include "tests/fuzz/fuzz_target.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  wtmvs::fuzz::RejectingInputErrors([&] {
    const wtmvs::bridge::Mat mat = wtmvs::train::ParsePfm(std::vector<uint8_t>(data, data + size), "depth.pfm");
    if (mat.data.size() != static_cast<size_t>(mat.width) * mat.height * mat.channels) __builtin_trap();
    for (const float v : mat.data) {
      if (!std::isfinite(v)) __builtin_trap();  // non-finite samples are read as 0
    }
  });
  return 0;
}

namespace wtmvs::fuzz {

std::vector<std::vector<uint8_t>> FuzzSeeds() {
  std::vector<std::vector<uint8_t>> seeds;
  for (const std::string magic : {"Pf", "PF"}) {
    const int channels = magic == "PF" ? 3 : 1;
    const std::string header = magic + "\n3 2\n-1\n";
    std::vector<uint8_t> seed(header.begin(), header.end());
    for (int i = 0; i < 6 * channels; ++i) {
      const float v = 0.25f * i;
      uint8_t b[4];
      std::memcpy(b, &v, 4);
      seed.insert(seed.end(), b, b + 4);
    }
    seeds.push_back(seed);
  }
  return seeds;
}

}  // namespace wtmvs::fuzz
