// Fuzzes the bounding-box reader of `eval --Eval.bbox_path`.
#include <string>

#include "colmap_bridge/errors.h"
#include "colmap_bridge/file_utils.h"
#include "fusion/bounding_box.h"
#include "tests/fuzz/fuzz_target.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const auto box = wtmvs::fusion::ParseBoundingBox(wtmvs::bridge::Split(text, '\n'), "bbox.txt");
    if (!box.min.allFinite() || !box.max.allFinite() || (box.min.array() > box.max.array()).any()) __builtin_trap();
  } catch (const wtmvs::bridge::InputError&) {
  }
  return 0;
}

namespace wtmvs::fuzz {

std::vector<std::vector<uint8_t>> FuzzSeeds() {
  const std::string box = "-1.5 -2 0\n1.5 2e0 3.25\n";
  return {std::vector<uint8_t>(box.begin(), box.end())};
}

}  // namespace wtmvs::fuzz
