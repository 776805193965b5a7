// Parallel loops over rows of unequal cost for the project's CPU kernels.
#pragma once

#include <algorithm>
#include <cstdint>

#include <ATen/Parallel.h>

namespace wtmvs::model {

// Chunks per thread: enough that uneven rows even out, few enough that each
// chunk keeps its rows' locality.
constexpr int64_t kChunksPerThread = 8;

// How many `thread` values ParallelForChunks hands out: size per-thread
// buffers by it.
inline int64_t ParallelChunkThreads() { return std::max(1, at::get_num_threads()); }

// Calls f(thread, begin, end) for [0, n) cut into up to kChunksPerThread x
// threads equal chunks, chunk c on thread c % threads. at::parallel_for's
// own split gives each thread one contiguous half: where the rows' cost
// drifts along the range (warped rows leaving the source, depth planes
// whose rays miss it) one thread then waits for the other. `thread` is in
// [0, ParallelChunkThreads()), so a thread's own buffers can be indexed by
// it; run inside another parallel region the chunks run in order on the
// calling thread, with the same `thread` values.
template <typename F>
void ParallelForChunks(int64_t n, F&& f) {
  if (n <= 0) return;
  const int64_t threads = ParallelChunkThreads();
  const int64_t chunks = std::min(n, threads * kChunksPerThread);
  at::parallel_for(0, threads, 1, [&](int64_t first, int64_t last) {
    for (int64_t t = first; t < last; ++t) {
      for (int64_t c = t; c < chunks; c += threads) f(t, c * n / chunks, (c + 1) * n / chunks);
    }
  });
}

}  // namespace wtmvs::model
