// Bytes of CPU tensor memory live while a LiveMemoryTracker is alive, and
// their peak: every allocation and free of c10's CPU allocator on the
// thread that constructed the tracker, through the allocator's
// memory-profiling hook (thread-local debug info).
//
// Counts what the network holds, not what the C library keeps for reuse
// (RSS). Not counted: memory allocated before the tracker started (a free of
// it is ignored) and allocations on the other threads of an OpenMP
// at::parallel_for (scratch inside kernels; the tensors a module returns are
// allocated on the calling thread).
#pragma once

#include <cstdint>
#include <memory>

namespace wtmvs::model {

class LiveMemoryTracker {
 public:
  LiveMemoryTracker();
  ~LiveMemoryTracker();
  LiveMemoryTracker(const LiveMemoryTracker&) = delete;
  LiveMemoryTracker& operator=(const LiveMemoryTracker&) = delete;

  // Bytes allocated since construction and not yet freed.
  int64_t current_bytes() const;
  // Highest current_bytes() since construction.
  int64_t peak_bytes() const;

  struct State;

 private:
  std::shared_ptr<State> state_;
};

}  // namespace wtmvs::model
