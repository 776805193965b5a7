// Fuzzes the MVSNet pair.txt view-list reader.
#include <string>

#include "colmap_bridge/errors.h"
#include "colmap_bridge/file_utils.h"
#include "model/train/mvsnet_io.h"
#include "tests/fuzz/fuzz_target.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    for (const auto& pair : wtmvs::train::ParsePairFile(wtmvs::bridge::Split(text, '\n'), "pair.txt")) {
      if (pair.ref < 0) __builtin_trap();
      for (const int src : pair.srcs) {
        if (src < 0) __builtin_trap();
      }
    }
  } catch (const wtmvs::bridge::InputError&) {
  }
  return 0;
}

namespace wtmvs::fuzz {

std::vector<std::vector<uint8_t>> FuzzSeeds() {
  const std::string pair = "3\n0\n2 1 812.5 2 301.25\n1\n2 0 812.5 2 640\n2\n1 1 640\n";
  return {std::vector<uint8_t>(pair.begin(), pair.end())};
}

}  // namespace wtmvs::fuzz
