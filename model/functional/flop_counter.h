// Floating-point operations of the ATen operators that carry a network's
// arithmetic, counted while a FlopCounter is alive (through ATen's
// RecordFunction observers, so what runs is what is counted, on any thread).
//
// Counted, as 2 FLOPs per multiply-add:
//   aten::convolution (all conv / conv_transpose variants),
//   aten::mm, bmm, addmm, baddbmm, addbmm (Linear and matmul end in these),
//   wtmvs::onednn_matmul (model/functional/gemm.h's oneDNN products),
//   the fused scaled-dot-product-attention kernels (Q K^T and P V),
//   aten::grid_sampler_2d / 3d (bilinear 4 taps, trilinear 8 taps per value),
//   wtmvs::warped_group_correlation (bilinear sample + correlation per
//   reference channel, depth and pixel) and wtmvs::group_wise_correlation.
// Not counted: element-wise operators (norms, softmax, activations, adds),
// which are memory-bound; a block with few counted FLOPs is bandwidth-bound.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <ATen/record_function.h>

namespace wtmvs::model {

// What the count of one operator call needs: its name, the sizes of its
// tensor arguments in order (empty for a non-tensor argument), whether a
// convolution is transposed, and the sizes of its first output.
struct OperatorCall {
  std::string name;
  std::vector<std::vector<int64_t>> inputs;
  bool transposed = false;
  std::vector<int64_t> output;
};

// FLOPs of one operator call (0 for an operator not in the list above).
double OperatorFlops(const OperatorCall& call);

// Counts OperatorFlops of every operator call between construction and
// destruction. One counter at a time per process.
class FlopCounter {
 public:
  FlopCounter();
  ~FlopCounter();
  FlopCounter(const FlopCounter&) = delete;
  FlopCounter& operator=(const FlopCounter&) = delete;

  double flops() const;

 private:
  at::CallbackHandle handle_;
};

}  // namespace wtmvs::model
