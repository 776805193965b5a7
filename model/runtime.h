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
  // in peak RSS; the process holds its peak until it exits. These are
  // glibc's settings: a build linked with TCMalloc (the default where
  // libtcmalloc-minimal4 is found, cmake/WtmvsTorch.cmake) keeps freed
  // memory in TCMalloc's own page heap, with ~250 MB less fragmentation at
  // a training step's peak, and ignores them.
  bool keep_freed_memory = true;
  // "cpu", "cuda" or "cuda:N".
  std::string device = "cpu";
  // Transformer matmuls (model/functional/matmul_precision.h): "fp32",
  // "bf16", or "auto" (bf16 on a CPU device whose CPU multiplies bfloat16
  // natively, AMX or AVX512-BF16; fp32 otherwise).
  std::string precision = "fp32";
  // Float32 matrix products (model/functional/gemm.h): "blas" (LibTorch's
  // BLAS, MKL in the PyPI wheel), "onednn", or "auto" (oneDNN on a
  // non-Intel CPU with AVX-512, where MKL runs its AVX2 code; blas
  // otherwise). Results differ by summation order only.
  std::string gemm_backend = "auto";

  void Check() const;  // throws std::invalid_argument
};

// Applies the options (threads, allocator, matmul precision and backend); returns the
// device to run on (ResolveDevice: a CUDA device loads the CUDA backend).
// Throws std::invalid_argument if a CUDA device is asked for but unavailable.
torch::Device ConfigureRuntime(const RuntimeOptions& options);

// The precision `precision` ("auto", "fp32", "bf16") means on `device`.
MatmulPrecision ResolveMatmulPrecision(const std::string& precision, const torch::Device& device);

// One line: LibTorch version, threads, matmul precision and backend, CUDA availability
// ("not loaded" in a CPU run of an on-demand build: asking would load it).
std::string DescribeRuntime();

// Whether a CUDA device is usable. A build against a CUDA LibTorch links its
// CPU libraries only (cmake/WtmvsTorch.cmake: ~370 MB less resident memory
// a process); the first call loads libtorch_cuda.so, which registers the
// CUDA kernels and hooks. ATen caches its first answer about CUDA (a seed,
// a device count), so this must come before any such question in a process
// that may use the GPU: ConfigureRuntime calls it for a CUDA device.
bool CudaAvailable();

// Where CudaAvailable loaded the CUDA backend from, or why it could not
// (empty before the first call, and in builds that link it at start).
std::string CudaBackendSource();

// Whether this build loads LibTorch's CUDA backend on demand.
bool LoadsCudaOnDemand();

// The device `name` ("cpu", "cuda", "cuda:N") names, the CUDA backend loaded
// for a CUDA one (CudaAvailable: call before anything asks ATen about CUDA,
// a seed included). Throws std::invalid_argument if that device is
// unusable or does not exist.
torch::Device ResolveDevice(const std::string& name);

}  // namespace wtmvs::model
