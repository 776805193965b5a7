// Process-wide LibTorch settings shared by every command that runs the network:
// intra-op threads, the glibc allocator policy and the compute device.
#pragma once

#include <string>

#include <torch/types.h>

#include "model/functional/matmul_precision.h"

namespace wtmvs::model {

struct RuntimeOptions {
  // Intra-op threads; <= 0 uses every hardware thread. LibTorch's own default
  // is 1 on some VMs, which halves throughput.
  int num_threads = -1;
  // Keep freed tensor memory in the process (mallopt M_MMAP_MAX = 0,
  // M_TRIM_THRESHOLD = -1: the heap is never trimmed, so no pass re-faults
  // what the previous one freed; M_ARENA_MAX = 1: worker threads reuse the
  // same heap): 1.5-2x faster CPU inference for ~2x the live tensor memory
  // in peak RSS; the process holds its peak until it exits.
  bool keep_freed_memory = true;
  // "cpu", "cuda" or "cuda:N".
  std::string device = "cpu";
  // Transformer matmuls (model/functional/matmul_precision.h): "fp32",
  // "bf16", or "auto" (bf16 on a CPU device whose CPU multiplies bfloat16
  // natively, AMX or AVX512-BF16; fp32 otherwise).
  std::string precision = "fp32";

  void Check() const;  // throws std::invalid_argument
};

// Applies the options (threads, allocator, matmul precision); returns the
// device to run on. Throws
// std::invalid_argument if a CUDA device is asked for but unavailable.
torch::Device ConfigureRuntime(const RuntimeOptions& options);

// The precision `precision` ("auto", "fp32", "bf16") means on `device`.
MatmulPrecision ResolveMatmulPrecision(const std::string& precision, const torch::Device& device);

// One line: LibTorch version, threads, matmul precision, CUDA availability.
std::string DescribeRuntime();

}  // namespace wtmvs::model
