// Fuzzes the MVSNet {id:08d}_cam.txt camera reader.
#include <cmath>
#include <string>

#include "model/train/mvsnet_io.h"
#include "tests/fuzz/fuzz_target.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  wtmvs::fuzz::RejectingInputErrors([&] {
    const auto camera = wtmvs::train::ParseMvsnetCamera(wtmvs::fuzz::InputLines(data, size), "00000000_cam.txt");
    if (!camera.extrinsic.allFinite() || !camera.intrinsic.allFinite()) __builtin_trap();
    if (!(camera.depth_min > 0 && camera.depth_max > camera.depth_min && std::isfinite(camera.depth_max))) {
      __builtin_trap();
    }
  });
  return 0;
}

namespace wtmvs::fuzz {

std::vector<std::vector<uint8_t>> FuzzSeeds() {
  const std::string head =
      "extrinsic\n1 0 0 0.5\n0 1 0 -0.25\n0 0 1 4\n0 0 0 1\n\nintrinsic\n400 0 160\n0 400 128\n0 0 1\n\n";
  return TextSeeds({head + "2.5 0.01\n", head + "2.5 0.01 192\n", head + "2.5 0.01 192 4.41\n"});
}

}  // namespace wtmvs::fuzz
