// The model's float32 matrix products (its linears, the 1x1x1 and block
// convolutions' products and their gradients) through one of two libraries
// in LibTorch: its BLAS (ATen's mm / addmm: MKL in the PyPI wheel) or
// oneDNN's matmul. MKL takes its AVX2 code on AMD CPUs, AVX-512 ones
// included; oneDNN picks its kernels by the instruction set alone, and on an
// AMD EPYC Zen 5 ran the model's shapes 2.2-2.8x faster (docs/benchmarks.md).
// Both accumulate in float32; results differ by summation order only.
// Process-wide, like at::set_num_threads (model::ConfigureRuntime sets it).
#pragma once

#include <string>

#include <torch/torch.h>

namespace wtmvs::model {

enum class GemmBackend { kBlas, kOneDnn };

void SetGemmBackend(GemmBackend backend);
GemmBackend GetGemmBackend();
const char* GemmBackendName(GemmBackend backend);  // "blas" / "onednn"

// Whether oneDNN's float32 matmul can run here: LibTorch exports it, was
// built with oneDNN enabled and takes float32 through it (a small product,
// once a process: 1.13 took bfloat16 only), and the CPU has AVX-512
// F/BW/VL/DQ (LibTorch refuses float32 through it on x86 without them).
bool OneDnnGemmAvailable();

// What "auto" means on this CPU: oneDNN where it is available and the CPU is
// not Intel's (MKL's own AVX-512 code runs on Intel CPUs only), else BLAS.
GemmBackend AutoGemmBackend();

// The backend `name` ("auto", "blas", "onednn") means here; "onednn" where it
// is unavailable throws std::invalid_argument.
GemmBackend ResolveGemmBackend(const std::string& name);

// out = a b, a [M, K], b [K, N] (contiguous or transposed views are read as
// they are), out [M, N] (not contiguous: torch::mm_out), float32 CPU tensors,
// through the set backend. No autograd.
void GemmInto(const torch::Tensor& a, const torch::Tensor& b, torch::Tensor& out);

// a b + bias (bias undefined, [N], [1, N] or [M, 1]) under autograd through
// the set backend, its gradients through the same backend; CUDA tensors,
// other dtypes and the BLAS backend take torch::mm / torch::addmm. With no
// gradient asked (custom functions' own bodies) no autograd node.
torch::Tensor Gemm(const torch::Tensor& a, const torch::Tensor& b, const torch::Tensor& bias = {});

// x weight^T + bias (F::linear: x [..., K], weight [N, K], bias [N] or
// undefined) through Gemm.
torch::Tensor GemmLinear(const torch::Tensor& x, const torch::Tensor& weight, const torch::Tensor& bias);

}  // namespace wtmvs::model
