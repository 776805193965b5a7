#include "model/functional/avx2_math.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <gtest/gtest.h>

#include "model/functional/cpu_features.h"

namespace wtmvs::model {
namespace {

#if defined(__x86_64__) || defined(__i386__)
// The largest relative error of Exp2NonPositive against std::exp2 over
// `count` points evenly spaced in [lo, hi], and whether every value below
// -126 came out as exactly 0.
struct Exp2Errors {
  double max_relative = 0;
  bool zero_below_range = true;
};

__attribute__((target("avx2,fma"))) Exp2Errors MeasureExp2(float lo, float hi, int count) {
  Exp2Errors errors;
  for (int i = 0; i < count; i += 8) {
    float y[8], out[8];
    for (int l = 0; l < 8; ++l) y[l] = lo + (hi - lo) * static_cast<float>(std::min(i + l, count - 1)) / (count - 1);
    _mm256_storeu_ps(out, Exp2NonPositive(_mm256_loadu_ps(y)));
    for (int l = 0; l < 8; ++l) {
      if (y[l] < -126.f) {
        errors.zero_below_range &= out[l] == 0.f;
      } else {
        const double expected = std::exp2(static_cast<double>(y[l]));
        errors.max_relative = std::max(errors.max_relative, std::abs(out[l] / expected - 1));
      }
    }
  }
  return errors;
}

// Whether 2^y comes out as exactly 0 in all eight lanes.
__attribute__((target("avx2,fma"))) bool ZeroAt(float y) {
  float out[8];
  _mm256_storeu_ps(out, Exp2NonPositive(_mm256_set1_ps(y)));
  for (float v : out) {
    if (v != 0.f) return false;
  }
  return true;
}
#endif

// 2^y over the attention's and the Gaussian's range, to the bound the
// header states (2.2e-7, two to four float ulps), the smallest normal floats
// included, and exactly 0 below -126 (masked scores).
TEST(Exp2NonPositive, MatchesExp2ToTheStatedBound) {
#if defined(__x86_64__) || defined(__i386__)
  if (!CpuHasAvx2Fma()) GTEST_SKIP() << "this CPU has no AVX2 and FMA: nothing calls the function";
  const Exp2Errors dense = MeasureExp2(-126.f, 0.f, 4000000);
  EXPECT_LT(dense.max_relative, 2.2e-7);
  const Exp2Errors near_one = MeasureExp2(-1.f, 0.f, 1000000);  // where the softmax's weights are
  EXPECT_LT(near_one.max_relative, 2.2e-7);
  const Exp2Errors below = MeasureExp2(-300.f, -126.001f, 10000);
  EXPECT_TRUE(below.zero_below_range);
  EXPECT_TRUE(ZeroAt(-std::numeric_limits<float>::infinity()));
  EXPECT_TRUE(ZeroAt(-1e30f));
#else
  GTEST_SKIP() << "x86 only";
#endif
}

}  // namespace
}  // namespace wtmvs::model
