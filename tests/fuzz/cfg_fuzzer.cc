// Fuzzes the patch-match.cfg parser (text, but user-edited and error-prone).
#include "colmap_bridge/workspace.h"
#include "tests/fuzz/fuzz_target.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  wtmvs::fuzz::RejectingInputErrors([&] {
    for (const auto& problem : wtmvs::bridge::ParsePatchMatchConfig(wtmvs::fuzz::InputLines(data, size), "cfg")) {
      if (problem.ref_name.empty()) __builtin_trap();
    }
  });
  return 0;
}

namespace wtmvs::fuzz {

std::vector<std::vector<uint8_t>> FuzzSeeds() {
  return TextSeeds({"# c\na.png\n__auto__, 20\nb.png\n__all__\nc.png\na.png, b.png\n"});
}

}  // namespace wtmvs::fuzz
