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
  // Buffers sized by ParallelChunkThreads() must cover every thread value below.
  EXPECT_EQ(ParallelChunkThreads(), 2);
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

// Inside another parallel region (two outer iterations, one per thread) each
// call runs its chunks on the calling thread, each index once, with thread
// values a per-thread buffer can be indexed by.
TEST(ParallelForChunks, NestedRunsEveryIndexOnce) {
  Threads threads(2);
  std::vector<std::vector<int64_t>> owners(2);
  std::vector<int> nested(2, 0);
  at::parallel_for(0, 2, 1, [&](int64_t begin, int64_t end) {
    for (int64_t k = begin; k < end; ++k) {
      nested[k] = at::in_parallel_region();
      owners[k] = ThreadOfEachIndex(100);
    }
  });
  for (int k = 0; k < 2; ++k) {
    EXPECT_TRUE(nested[k]) << "outer iteration " << k << " ran outside a parallel region";
    for (int64_t i = 0; i < 100; ++i) {
      EXPECT_GE(owners[k][i], 0) << "outer " << k << " index " << i;
      EXPECT_LT(owners[k][i], 2) << "outer " << k << " index " << i;
    }
  }
}

}  // namespace
}  // namespace wtmvs::model
