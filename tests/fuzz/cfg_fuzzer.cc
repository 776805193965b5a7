// Fuzzes the patch-match.cfg parser (text, but user-edited and error-prone).
#include <string>

#include "colmap_bridge/errors.h"
#include "colmap_bridge/file_utils.h"
#include "colmap_bridge/workspace.h"
#include "tests/fuzz/fuzz_target.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    for (const auto& problem : wtmvs::bridge::ParsePatchMatchConfig(wtmvs::bridge::Split(text, '\n'), "cfg")) {
      if (problem.ref_name.empty()) __builtin_trap();
    }
  } catch (const wtmvs::bridge::InputError&) {
  }
  return 0;
}

namespace wtmvs::fuzz {

std::vector<std::vector<uint8_t>> FuzzSeeds() {
  const std::string cfg = "# c\na.png\n__auto__, 20\nb.png\n__all__\nc.png\na.png, b.png\n";
  return {std::vector<uint8_t>(cfg.begin(), cfg.end())};
}

}  // namespace wtmvs::fuzz
