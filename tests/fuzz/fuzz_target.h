// Shared shape of the fuzz targets: each file defines the libFuzzer entry
// point and FuzzSeeds(), valid inputs the replay driver mutates. A target may
// throw bridge::InputError (a clean rejection); anything else is a finding.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size);

namespace wtmvs::fuzz {
std::vector<std::vector<uint8_t>> FuzzSeeds();
}  // namespace wtmvs::fuzz
