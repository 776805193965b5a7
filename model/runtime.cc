#include "model/runtime.h"

#include <dlfcn.h>
#include <link.h>
#include <malloc.h>

#include <atomic>
#include <sstream>
#include <stdexcept>
#include <thread>
#include <vector>

#include <ATen/Parallel.h>
#include <torch/cuda.h>
#include <torch/version.h>

#include "colmap_bridge/errors.h"
#include "model/functional/gemm.h"

namespace wtmvs::model {

namespace {

// What the one attempt to load LibTorch's CUDA backend gave.
struct CudaBackend {
  bool loaded = false;  // loaded now, or linked at start (or a LibTorch without CUDA)
  std::string source;   // where it was loaded from, or why it could not be
};

std::atomic<bool> g_cuda_tried{false};

#ifdef WTMVS_TORCH_CUDA_LIBRARY
// The folder of the libtorch_cpu.so this process loaded ("" if unknown).
std::string LoadedTorchFolder() {
  Dl_info info;
  if (dladdr(reinterpret_cast<void*>(&torch::cuda::is_available), &info) == 0 || info.dli_fname == nullptr) return "";
  const std::string path = info.dli_fname;
  const size_t slash = path.rfind('/');
  return slash == std::string::npos ? "" : path.substr(0, slash + 1);
}
#endif

// dlopen of libtorch_cuda.so: next to the libtorch_cpu.so this process
// loaded (the same LibTorch, wherever the loader found it: a bundle copied
// to a GPU machine finds that machine's), then by file name (RUNPATH,
// LD_LIBRARY_PATH), then at the path of the LibTorch this was built
// against. Its own RPATH finds the CUDA libraries.
CudaBackend LoadCudaBackend() {
  CudaBackend backend;
#ifdef WTMVS_TORCH_CUDA_LIBRARY
  std::string errors;
  const std::string folder = LoadedTorchFolder();
  std::vector<std::string> names = {"libtorch_cuda.so", WTMVS_TORCH_CUDA_LIBRARY};
  if (!folder.empty()) names.insert(names.begin(), folder + "libtorch_cuda.so");
  for (const std::string& name : names) {
    if (void* handle = dlopen(name.c_str(), RTLD_NOW | RTLD_GLOBAL)) {
      link_map* map = nullptr;
      backend.loaded = true;
      backend.source = dlinfo(handle, RTLD_DI_LINKMAP, &map) == 0 && map ? map->l_name : name;
      return backend;
    }
    const char* error = dlerror();
    errors += (errors.empty() ? "" : "; ") + (error ? std::string(error) : name);
  }
  backend.source = "could not load LibTorch's CUDA backend: " + errors;
#else
  backend.loaded = true;
#endif
  return backend;
}

// The backend, loaded on the first call (thread-safe, once).
const CudaBackend& Backend() {
  static const CudaBackend backend = [] {
    CudaBackend loaded = LoadCudaBackend();
    g_cuda_tried = true;
    return loaded;
  }();
  return backend;
}

}  // namespace

bool LoadsCudaOnDemand() {
#ifdef WTMVS_TORCH_CUDA_LIBRARY
  return true;
#else
  return false;
#endif
}

bool CudaAvailable() { return Backend().loaded && torch::cuda::is_available(); }

std::string CudaBackendSource() { return g_cuda_tried ? Backend().source : std::string(); }

torch::Device ResolveDevice(const std::string& name) {
  const torch::Device device(name);
  if (device.is_cuda() && !CudaAvailable()) {
    throw std::invalid_argument("device '" + name + "' requested but this LibTorch has no usable CUDA device" +
                                (Backend().loaded ? "" : " (" + Backend().source + ")"));
  }
  if (device.is_cuda() && device.has_index() && device.index() >= static_cast<int>(torch::cuda::device_count())) {
    throw std::invalid_argument("device '" + name + "' does not exist");
  }
  return device;
}

void RuntimeOptions::Check() const {
  bridge::CheckOption(device == "cpu" || device.rfind("cuda", 0) == 0,
                      "device must be cpu, cuda or cuda:N, got '" + device + "'");
  bridge::CheckOption(precision == "auto" || precision == "fp32" || precision == "bf16",
                      "precision must be auto, fp32 or bf16, got '" + precision + "'");
  bridge::CheckOption(gemm_backend == "auto" || gemm_backend == "blas" || gemm_backend == "onednn",
                      "gemm_backend must be auto, blas or onednn, got '" + gemm_backend + "'");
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
  const torch::Device device = ResolveDevice(options.device);
  SetMatmulPrecision(ResolveMatmulPrecision(options.precision, device));
  SetGemmBackend(ResolveGemmBackend(options.gemm_backend));  // CPU products only
  return device;
}

std::string DescribeRuntime() {
  std::ostringstream s;
  s << "LibTorch " << TORCH_VERSION_MAJOR << "." << TORCH_VERSION_MINOR << "."
    << TORCH_VERSION_PATCH << ", " << at::get_num_threads() << " threads, "
    << MatmulPrecisionName(GetMatmulPrecision()) << " transformer matmuls"
    << (CpuHasNativeBFloat16() ? " (CPU has bf16)" : "") << ", " << GemmBackendName(GetGemmBackend())
    << " float32 products, CUDA ";
  // Asking an on-demand build before the backend is loaded would make ATen
  // answer "no CUDA" for the rest of the process.
  if (LoadsCudaOnDemand() && !g_cuda_tried) {
    s << "not loaded";
  } else {
    s << (CudaAvailable() ? "available" : "not available");
  }
  return s.str();
}

}  // namespace wtmvs::model
