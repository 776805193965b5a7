// Deterministic random numbers from a counter (splitmix64 of a seed and three
// indices), so that the refinement's draws do not depend on the order or the
// thread that makes them.
#pragma once

#include <cstdint>

namespace wtmvs::model {

inline uint64_t CounterHash(uint64_t seed, uint64_t a, uint64_t b, uint64_t c) {
  uint64_t z = seed * 0x9E3779B97F4A7C15ull ^ (a * 0xBF58476D1CE4E5B9ull) ^ (b * 0x94D049BB133111EBull) ^
               (c + 0x632BE59BD9B4E019ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

// Uniform in [0, 1).
inline double CounterUniform(uint64_t seed, uint64_t a, uint64_t b, uint64_t c) {
  return static_cast<double>(CounterHash(seed, a, b, c) >> 11) * 0x1.0p-53;
}

}  // namespace wtmvs::model
