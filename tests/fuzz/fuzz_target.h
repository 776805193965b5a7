// Shared shape of the fuzz targets: each file defines the libFuzzer entry
// point and FuzzSeeds(), valid inputs the replay driver mutates. A target may
// throw bridge::InputError (a clean rejection); anything else is a finding.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "colmap_bridge/errors.h"
#include "colmap_bridge/file_utils.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size);

namespace wtmvs::fuzz {

std::vector<std::vector<uint8_t>> FuzzSeeds();

// The input as a text reader's lines (split on '\n').
inline std::vector<std::string> InputLines(const uint8_t* data, size_t size) {
  return bridge::Split(std::string(reinterpret_cast<const char*>(data), size), '\n');
}

// Seeds written as text.
inline std::vector<std::vector<uint8_t>> TextSeeds(const std::vector<std::string>& texts) {
  std::vector<std::vector<uint8_t>> seeds;
  for (const auto& text : texts) seeds.emplace_back(text.begin(), text.end());
  return seeds;
}

// Runs `parse`: an InputError is a clean rejection; anything else escapes to
// the fuzzer (a finding).
template <typename Parse>
void RejectingInputErrors(Parse&& parse) {
  try {
    parse();
  } catch (const bridge::InputError&) {
  }
}

}  // namespace wtmvs::fuzz
