// Fuzzes the MVSNet pair.txt view-list reader.
#include "model/train/mvsnet_io.h"
#include "tests/fuzz/fuzz_target.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  wtmvs::fuzz::RejectingInputErrors([&] {
    for (const auto& pair : wtmvs::train::ParsePairFile(wtmvs::fuzz::InputLines(data, size), "pair.txt")) {
      if (pair.ref < 0) __builtin_trap();
      for (const int src : pair.srcs) {
        if (src < 0) __builtin_trap();
      }
    }
  });
  return 0;
}

namespace wtmvs::fuzz {

std::vector<std::vector<uint8_t>> FuzzSeeds() {
  return TextSeeds({"3\n0\n2 1 812.5 2 301.25\n1\n2 0 812.5 2 640\n2\n1 1 640\n"});
}

}  // namespace wtmvs::fuzz
