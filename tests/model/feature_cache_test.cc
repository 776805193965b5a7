#include "model/feature_cache.h"

#include <gtest/gtest.h>

namespace wtmvs::model {
namespace {

// A view's features of `mb` MB (float32, one scale), filled with `value`.
ViewFeatures Features(int mb, float value) {
  return {torch::full({1, mb, 512, 512}, value)};  // 512 x 512 floats: 1 MB a channel
}

TEST(FeatureCache, KeepsWhatFitsAndDropsTheLeastRecentlyUsed) {
  FeatureCache cache(int64_t{3} << 20);
  EXPECT_TRUE(cache.Find("a").empty());
  cache.Insert("a", Features(1, 1));
  cache.Insert("b", Features(1, 2));
  cache.Insert("c", Features(1, 3));
  EXPECT_EQ(cache.size(), 3u);
  EXPECT_EQ(cache.bytes(), int64_t{3} << 20);
  ASSERT_FALSE(cache.Find("a").empty());  // "a" now the most recently used: "b" goes first
  cache.Insert("d", Features(1, 4));
  EXPECT_TRUE(cache.Find("b").empty());
  EXPECT_EQ(cache.Find("a")[0][0][0][0][0].item<float>(), 1.f);
  EXPECT_EQ(cache.Find("d")[0][0][0][0][0].item<float>(), 4.f);
  // Stored again under a key it has: replaced, counted once.
  cache.Insert("d", Features(2, 5));
  EXPECT_LE(cache.bytes(), int64_t{3} << 20);
  EXPECT_EQ(cache.Find("d")[0][0][0][0][0].item<float>(), 5.f);
  EXPECT_EQ(cache.Find("d")[0].size(1), 2);
  // Larger than the whole budget: not kept, nothing else dropped for it.
  const size_t before = cache.size();
  cache.Insert("e", Features(4, 6));
  EXPECT_TRUE(cache.Find("e").empty());
  EXPECT_EQ(cache.size(), before);
  EXPECT_GT(cache.hits(), 0);
  EXPECT_GT(cache.misses(), 0);
}

TEST(FeatureCache, ZeroBytesKeepsNothing) {
  FeatureCache cache(0);
  cache.Insert("a", Features(1, 1));
  EXPECT_EQ(cache.size(), 0u);
  EXPECT_TRUE(cache.Find("a").empty());
}

}  // namespace
}  // namespace wtmvs::model
