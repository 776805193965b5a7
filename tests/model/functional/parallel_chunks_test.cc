#include "model/functional/parallel_chunks.h"

#include <mutex>
#include <vector>

#include <gtest/gtest.h>

namespace wtmvs::model {
namespace {

// Restores the thread count however a test ends.
struct Threads {
  explicit Threads(int n) : before(at::get_num_threads()) { at::set_num_threads(n); }
  ~Threads() { at::set_num_threads(before); }
  int before;
};

// For each index of [0, n) the thread that ran it (-1: none; -2: more than once).
std::vector<int64_t> ThreadOfEachIndex(int64_t n) {
  std::vector<int64_t> owner(n, -1);
  std::mutex lock;
  ParallelForChunks(n, [&](int64_t thread, int64_t begin, int64_t end) {
    std::lock_guard<std::mutex> guard(lock);
    for (int64_t i = begin; i < end; ++i) owner[i] = owner[i] == -1 ? thread : -2;
  });
  return owner;
}

TEST(ParallelForChunks, RunsEveryIndexOnceOnAThreadInRange) {
  Threads threads(2);
  for (int64_t n : {0, 1, 3, 17, 1000}) {
    const std::vector<int64_t> owner = ThreadOfEachIndex(n);
    for (int64_t i = 0; i < n; ++i) {
      EXPECT_GE(owner[i], 0) << "index " << i << " of " << n;
      EXPECT_LT(owner[i], 2) << "index " << i << " of " << n;
    }
  }
}

// 160 rows on 2 threads: 16 chunks of 10, dealt in turn, so both threads
// hold rows from the start and from the end of the range (a contiguous split
// would give thread 0 the first half only).
TEST(ParallelForChunks, DealsChunksInTurn) {
  Threads threads(2);
  const std::vector<int64_t> owner = ThreadOfEachIndex(160);
  for (int64_t i = 0; i < 160; ++i) EXPECT_EQ(owner[i], (i / 10) % 2) << "index " << i;
}

// Inside another parallel region the chunks run on the calling thread, each once.
TEST(ParallelForChunks, NestedRunsEveryIndexOnce) {
  Threads threads(2);
  std::vector<int64_t> owner;
  at::parallel_for(0, 1, 1, [&](int64_t, int64_t) { owner = ThreadOfEachIndex(100); });
  for (int64_t i = 0; i < 100; ++i) {
    EXPECT_GE(owner[i], 0) << "index " << i;
    EXPECT_LT(owner[i], 2) << "index " << i;
  }
}

}  // namespace
}  // namespace wtmvs::model
