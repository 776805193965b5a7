#include "model/runtime.h"

#include <malloc.h>

#include <sstream>
#include <stdexcept>
#include <thread>

#include <ATen/Parallel.h>
#include <torch/cuda.h>
#include <torch/version.h>

#include "colmap_bridge/errors.h"

namespace wtmvs::model {

void RuntimeOptions::Check() const {
  bridge::CheckOption(device == "cpu" || device.rfind("cuda", 0) == 0,
                      "device must be cpu, cuda or cuda:N, got '" + device + "'");
  bridge::CheckOption(precision == "auto" || precision == "fp32" || precision == "bf16",
                      "precision must be auto, fp32 or bf16, got '" + precision + "'");
}

MatmulPrecision ResolveMatmulPrecision(const std::string& precision, const torch::Device& device) {
  if (precision == "bf16") return MatmulPrecision::kBFloat16;
  if (precision == "auto" && device.is_cpu() && CpuHasNativeBFloat16()) return MatmulPrecision::kBFloat16;
  return MatmulPrecision::kFloat32;
}

torch::Device ConfigureRuntime(const RuntimeOptions& options) {
  options.Check();
  const int threads = options.num_threads > 0
                          ? options.num_threads
                          : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  at::set_num_threads(threads);
  if (options.keep_freed_memory) {
    mallopt(M_MMAP_MAX, 0);
    mallopt(M_TRIM_THRESHOLD, -1);  // never return the heap top to the system
    // One heap for all threads: the OpenMP workers' allocations reuse what the
    // main thread freed instead of each keeping a peak heap of its own.
    mallopt(M_ARENA_MAX, 1);
  }
  const torch::Device device(options.device);
  if (device.is_cuda() && !torch::cuda::is_available()) {
    throw std::invalid_argument("device '" + options.device +
                                "' requested but this LibTorch has no usable CUDA device");
  }
  if (device.is_cuda() && device.has_index() &&
      device.index() >= static_cast<int>(torch::cuda::device_count())) {
    throw std::invalid_argument("device '" + options.device + "' does not exist");
  }
  SetMatmulPrecision(ResolveMatmulPrecision(options.precision, device));
  return device;
}

std::string DescribeRuntime() {
  std::ostringstream s;
  s << "LibTorch " << TORCH_VERSION_MAJOR << "." << TORCH_VERSION_MINOR << "."
    << TORCH_VERSION_PATCH << ", " << at::get_num_threads() << " threads, "
    << MatmulPrecisionName(GetMatmulPrecision()) << " transformer matmuls"
    << (CpuHasNativeBFloat16() ? " (CPU has bf16)" : "") << ", CUDA "
    << (torch::cuda::is_available() ? "available" : "not available");
  return s.str();
}

}  // namespace wtmvs::model
