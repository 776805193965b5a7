#include "model/functional/memory_tracker.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <ATen/Parallel.h>

#include <atomic>
#include <thread>

namespace wtmvs::model {
namespace {

constexpr int64_t kFloats = 1 << 20;  // 4 MiB a tensor
constexpr int64_t kBytes = kFloats * 4;
// Scalars wrapped as tensors (x * 2) add a few bytes.
constexpr double kSlack = 1024;

TEST(LiveMemoryTracker, CountsLiveTensorsAndTheirPeak) {
  const torch::Tensor before = torch::empty({kFloats});
  LiveMemoryTracker tracker;
  EXPECT_EQ(tracker.current_bytes(), 0);
  {
    torch::Tensor a = torch::empty({kFloats});
    torch::Tensor b = torch::empty({2 * kFloats});
    EXPECT_EQ(tracker.current_bytes(), 3 * kBytes);
    a.reset();
    EXPECT_EQ(tracker.current_bytes(), 2 * kBytes);
    EXPECT_EQ(tracker.peak_bytes(), 3 * kBytes);
  }
  EXPECT_EQ(tracker.current_bytes(), 0);
  EXPECT_EQ(tracker.peak_bytes(), 3 * kBytes);
}

TEST(LiveMemoryTracker, OutOfPlaceHoldsInputAndOutputInPlaceNothingNew) {
  {
    LiveMemoryTracker tracker;
    torch::Tensor x = torch::ones({kFloats});
    x = x * 2;
    EXPECT_NEAR(tracker.peak_bytes(), 2 * kBytes, kSlack);
    EXPECT_NEAR(tracker.current_bytes(), kBytes, kSlack);
  }
  LiveMemoryTracker tracker;
  torch::Tensor x = torch::ones({kFloats});
  x.mul_(2);
  EXPECT_NEAR(tracker.peak_bytes(), kBytes, kSlack);
}

TEST(LiveMemoryTracker, IgnoresMemoryFromBeforeAndStopsWhenDestroyed) {
  torch::Tensor old = torch::empty({kFloats});
  int64_t after_free = -1;
  {
    LiveMemoryTracker tracker;
    old.reset();  // allocated before the tracker: not subtracted
    after_free = tracker.current_bytes();
  }
  EXPECT_EQ(after_free, 0);
  torch::Tensor later = torch::empty({kFloats});
  LiveMemoryTracker tracker;
  later.reset();
  EXPECT_EQ(tracker.current_bytes(), 0);
  EXPECT_EQ(tracker.peak_bytes(), 0);
}

TEST(LiveMemoryTracker, CountsTheCallingThreadOnly) {
  if (at::get_num_threads() < 2) at::set_num_threads(2);
  LiveMemoryTracker tracker;
  const std::thread::id caller = std::this_thread::get_id();
  std::vector<torch::Tensor> held(8);
  std::atomic<int> on_caller{0}, elsewhere{0};
  at::parallel_for(0, 8, 1, [&](int64_t begin, int64_t end) {
    for (int64_t i = begin; i < end; ++i) {
      held[i] = torch::empty({kFloats});
      (std::this_thread::get_id() == caller ? on_caller : elsewhere)++;
    }
  });
  ASSERT_GT(elsewhere.load(), 0) << "the loop never left the calling thread (project not built with OpenMP?)";
  EXPECT_EQ(tracker.current_bytes(), on_caller.load() * kBytes);
}

}  // namespace
}  // namespace wtmvs::model
