// Fuzzes the MVSNet {id:08d}_cam.txt camera reader.
#include <cmath>
#include <string>

#include "colmap_bridge/errors.h"
#include "colmap_bridge/file_utils.h"
#include "model/train/mvsnet_io.h"
#include "tests/fuzz/fuzz_target.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const auto camera = wtmvs::train::ParseMvsnetCamera(wtmvs::bridge::Split(text, '\n'), "00000000_cam.txt");
    if (!camera.extrinsic.allFinite() || !camera.intrinsic.allFinite()) __builtin_trap();
    if (!(camera.depth_min > 0 && camera.depth_max > camera.depth_min && std::isfinite(camera.depth_max))) {
      __builtin_trap();
    }
  } catch (const wtmvs::bridge::InputError&) {
  }
  return 0;
}

namespace wtmvs::fuzz {

std::vector<std::vector<uint8_t>> FuzzSeeds() {
  std::vector<std::vector<uint8_t>> seeds;
  const std::string head =
      "extrinsic\n1 0 0 0.5\n0 1 0 -0.25\n0 0 1 4\n0 0 0 1\n\nintrinsic\n400 0 160\n0 400 128\n0 0 1\n\n";
  for (const std::string depth : {"2.5 0.01\n", "2.5 0.01 192\n", "2.5 0.01 192 4.41\n"}) {
    const std::string cam = head + depth;
    seeds.emplace_back(cam.begin(), cam.end());
  }
  return seeds;
}

}  // namespace wtmvs::fuzz
