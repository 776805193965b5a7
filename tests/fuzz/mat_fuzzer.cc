// Fuzzes the dense map (Mat) parser for every map kind. The first input byte
// selects the kind.
#include <string>

#include "colmap_bridge/mat_io.h"
#include "tests/fuzz/fuzz_target.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  using wtmvs::bridge::MapKind;
  const MapKind kinds[] = {MapKind::kAny, MapKind::kDepth, MapKind::kNormal, MapKind::kConfidence};
  const std::vector<uint8_t> bytes(data + 1, data + size);
  wtmvs::fuzz::RejectingInputErrors([&] {
    const wtmvs::bridge::Mat mat = wtmvs::bridge::ParseMat(bytes, "map.bin", kinds[data[0] % 4]);
    // A parsed map must be internally consistent.
    if (mat.data.size() != static_cast<size_t>(mat.width) * mat.height * mat.channels) __builtin_trap();
  });
  return 0;
}

namespace wtmvs::fuzz {

std::vector<std::vector<uint8_t>> FuzzSeeds() {
  std::vector<std::vector<uint8_t>> seeds;
  for (int channels : {1, 3}) {
    const std::string header = "3&2&" + std::to_string(channels) + "&";
    std::vector<uint8_t> seed{static_cast<uint8_t>(channels == 1 ? 1 : 2)};
    seed.insert(seed.end(), header.begin(), header.end());
    for (int i = 0; i < 6 * channels; ++i) {
      const float v = 0.5f * i;
      const auto* p = reinterpret_cast<const uint8_t*>(&v);
      seed.insert(seed.end(), p, p + 4);
    }
    seeds.push_back(seed);
  }
  return seeds;
}

}  // namespace wtmvs::fuzz
