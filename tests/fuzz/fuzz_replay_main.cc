// Without libFuzzer: replays each target's seeds and deterministic mutations
// of them (every truncation, bit flips, byte overwrites, 0xFF runs). Any
// exception other than InputError, or a crash, fails the CTest test.
#include <iostream>
#include <random>

#include "tests/fuzz/fuzz_target.h"

int main(int argc, char** argv) {
  const int iterations = argc > 1 ? std::atoi(argv[1]) : 3000;
  std::mt19937 rng(12345);
  size_t runs = 0;
  for (const auto& seed : wtmvs::fuzz::FuzzSeeds()) {
    auto run = [&](const std::vector<uint8_t>& input) {
      LLVMFuzzerTestOneInput(input.data(), input.size());
      ++runs;
    };
    run(seed);
    for (size_t len = 0; len < seed.size(); ++len) {
      run(std::vector<uint8_t>(seed.begin(), seed.begin() + len));
    }
    for (int i = 0; i < iterations; ++i) {
      std::vector<uint8_t> input = seed;
      const int edits = 1 + static_cast<int>(rng() % 4);
      for (int e = 0; e < edits && input.size() > 1; ++e) {
        const size_t pos = 1 + rng() % (input.size() - 1);  // keep the selector byte
        switch (rng() % 3) {
          case 0: input[pos] ^= static_cast<uint8_t>(1u << (rng() % 8)); break;
          case 1: input[pos] = static_cast<uint8_t>(rng()); break;
          default:
            for (size_t k = pos; k < std::min(input.size(), pos + 8); ++k) input[k] = 0xFF;
        }
      }
      run(input);
    }
  }
  std::cout << runs << " inputs replayed without a crash" << std::endl;
  return 0;
}
