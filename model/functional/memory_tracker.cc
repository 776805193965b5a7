#include "model/functional/memory_tracker.h"

#include <algorithm>
#include <mutex>
#include <unordered_map>

#include <c10/core/Allocator.h>
#include <c10/util/ThreadLocalDebugInfo.h>

namespace wtmvs::model {

struct LiveMemoryTracker::State {
  std::mutex mutex;
  std::unordered_map<void*, int64_t> live;  // allocations seen, by pointer
  int64_t current = 0;
  int64_t peak = 0;

  void Record(void* ptr, int64_t bytes) {
    std::lock_guard<std::mutex> lock(mutex);
    if (bytes > 0) {
      live[ptr] = bytes;
      current += bytes;
      peak = std::max(peak, current);
      return;
    }
    const auto it = live.find(ptr);
    if (it == live.end()) return;  // allocated before the tracker
    current -= it->second;
    live.erase(it);
  }
};

namespace {

// The type of reportMemoryUsage's totals: int64_t in LibTorch 1.x, size_t in 2.x.
template <typename T>
struct TotalArgument;
template <typename C, typename T>
struct TotalArgument<void (C::*)(void*, int64_t, T, T, c10::Device)> {
  using type = T;
};
using Total = TotalArgument<decltype(&c10::MemoryReportingInfoBase::reportMemoryUsage)>::type;

class Reporter : public c10::MemoryReportingInfoBase {
 public:
  explicit Reporter(std::shared_ptr<LiveMemoryTracker::State> state) : state_(std::move(state)) {}
  void reportMemoryUsage(void* ptr, int64_t alloc_size, Total, Total, c10::Device device) override {
    if (device.is_cpu()) state_->Record(ptr, alloc_size);
  }
  bool memoryProfilingEnabled() const override { return true; }

 private:
  std::shared_ptr<LiveMemoryTracker::State> state_;
};

}  // namespace

LiveMemoryTracker::LiveMemoryTracker() : state_(std::make_shared<State>()) {
  c10::ThreadLocalDebugInfo::_push(c10::DebugInfoKind::PROFILER_STATE, std::make_shared<Reporter>(state_));
}

LiveMemoryTracker::~LiveMemoryTracker() { c10::ThreadLocalDebugInfo::_pop(c10::DebugInfoKind::PROFILER_STATE); }

int64_t LiveMemoryTracker::current_bytes() const {
  std::lock_guard<std::mutex> lock(state_->mutex);
  return state_->current;
}

int64_t LiveMemoryTracker::peak_bytes() const {
  std::lock_guard<std::mutex> lock(state_->mutex);
  return state_->peak;
}

}  // namespace wtmvs::model
