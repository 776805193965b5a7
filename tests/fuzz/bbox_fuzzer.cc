// Fuzzes the bounding-box reader of `eval --Eval.bbox_path`.
#include "fusion/bounding_box.h"
#include "tests/fuzz/fuzz_target.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  wtmvs::fuzz::RejectingInputErrors([&] {
    const auto box = wtmvs::fusion::ParseBoundingBox(wtmvs::fuzz::InputLines(data, size), "bbox.txt");
    if (!box.min.allFinite() || !box.max.allFinite() || (box.min.array() > box.max.array()).any()) __builtin_trap();
  });
  return 0;
}

namespace wtmvs::fuzz {

std::vector<std::vector<uint8_t>> FuzzSeeds() { return TextSeeds({"-1.5 -2 0\n1.5 2e0 3.25\n"}); }

}  // namespace wtmvs::fuzz
