// Fuzzes the PLY point-cloud reader (eval reads clouds made by other tools).
#include <cmath>
#include <string>

#include "colmap_bridge/ply_io.h"
#include "tests/fuzz/fuzz_target.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  wtmvs::fuzz::RejectingInputErrors([&] {
    for (const auto& p : wtmvs::bridge::ParsePly(std::vector<uint8_t>(data, data + size), "cloud.ply")) {
      if (!p.xyz.allFinite() || !p.normal.allFinite()) __builtin_trap();
    }
  });
  return 0;
}

namespace wtmvs::fuzz {

std::vector<std::vector<uint8_t>> FuzzSeeds() {
  std::vector<std::vector<uint8_t>> seeds;
  // COLMAP's fused.ply layout (27 bytes a vertex) and an x, y, z-only cloud.
  for (const std::string props : {"property float x\nproperty float y\nproperty float z\nproperty float nx\n"
                                  "property float ny\nproperty float nz\nproperty uchar red\nproperty uchar green\n"
                                  "property uchar blue\n",
                                  "property float x\nproperty float y\nproperty float z\n"}) {
    const std::string header = "ply\nformat binary_little_endian 1.0\ncomment c\nelement vertex 2\n" + props +
                               "element face 0\nproperty list uchar int vertex_indices\nend_header\n";
    std::vector<uint8_t> seed(header.begin(), header.end());
    const size_t stride = props.size() > 60 ? 27 : 12;
    for (size_t i = 0; i < 2 * stride; ++i) seed.push_back(static_cast<uint8_t>(i % 4 == 3 ? 0x3f : i));
    seeds.push_back(seed);
  }
  return seeds;
}

}  // namespace wtmvs::fuzz
