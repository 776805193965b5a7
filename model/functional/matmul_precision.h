// Precision of the transformer blocks' matrix products: the attention
// products and the qkv / projection / MLP / merge / fuse / expand linears of
// WET and the cost transformer (not the convolutions, warping, softmax or
// norms). kBFloat16 rounds both operands to bfloat16 and multiplies them in
// bfloat16 with float32 accumulation (oneDNN: AMX or AVX512-BF16 where the
// CPU has them), returning float32; gradients flow through the casts.
// Process-wide, like at::set_num_threads (model::ConfigureRuntime sets it).
#pragma once

#include <string>

#include <torch/torch.h>

namespace wtmvs::model {

enum class MatmulPrecision { kFloat32, kBFloat16 };

void SetMatmulPrecision(MatmulPrecision precision);
MatmulPrecision GetMatmulPrecision();
const char* MatmulPrecisionName(MatmulPrecision precision);  // "fp32" / "bf16"

// Whether the CPU multiplies bfloat16 natively: the kernel reports the
// amx_bf16 or avx512_bf16 flag (Linux /proc/cpuinfo; false elsewhere).
bool CpuHasNativeBFloat16();

// Whether a float32 operand `t` is to be multiplied in bfloat16 now.
bool MultipliesInBFloat16(const torch::Tensor& t);

// a @ b (torch::matmul broadcasting) in the set precision; float32 result.
torch::Tensor PrecisionMatmul(const torch::Tensor& a, const torch::Tensor& b);

// x W^T + bias (F::linear; bias may be undefined) in the set precision;
// float32 result.
torch::Tensor PrecisionLinear(const torch::Tensor& x, const torch::Tensor& weight, const torch::Tensor& bias);
torch::Tensor PrecisionLinear(const torch::Tensor& x, const torch::nn::Linear& linear);

}  // namespace wtmvs::model
