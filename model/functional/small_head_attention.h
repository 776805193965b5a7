// Window attention for heads of few channels, on CPUs with AVX2 and FMA (16
// floats a vector with AVX-512 F, 8 with AVX2), at inference and in training
// (its own backward kernel). WET's heads have 4 channels (32 over 8 heads) and the Cost
// Transformer's 16, where LibTorch's flash-attention kernel spends ~3.6 ns
// a score on blocking around products of 4 multiply-adds; here each
// (window, head) pair computes the scores of four queries at a time as a
// register-tiled product (each loaded key vector serves the four), then each
// row's softmax (e^x as 2^(x log2 e) by a polynomial, relative error <= 2.2e-7) and the weighted sum of the
// values. Under autograd it also keeps each query's log-sum-exp, and the
// backward recomputes the softmax from it (flash attention's recomputation:
// no [B_, h, N, N] tensor is kept for the backward pass; each thread holds
// one pair's [N, N] softmax and its gradient while it works on that pair).
#pragma once

#include <torch/torch.h>

namespace wtmvs::model {

// Window attention on packed rows, as WindowAttention's projections give
// them: softmax(q k^T / sqrt(d) + bias + mask) v in each window of N tokens,
// the windows' tokens being rows of
//   qkv_or_q: [T, 3 C] (q, k, v side by side, each of `heads` heads of
//             d = C / heads channels side by side), kv undefined; or
//             [T, C] queries with kv [T, 2 C] (cross-attention);
//   tokens:   int32 [T], window b's token n being row tokens[b N + n] (a
//             permutation of the rows: windows gathered from a grid, shifted
//             or not, with no copy), or undefined for row b N + n;
//   bias [h, N, N] (may be undefined), mask [nW, N, N] added to window b as
//   mask[b % nW] (may be undefined)
// -> [T, C], row t the output of the query in row t, heads side by side.
// Undefined (nothing computed) unless SmallHeadAttentionCovers; the caller
// then takes its own path. Under autograd differentiable in qkv_or_q, kv and
// bias, the gradients written straight into tensors shaped as the inputs
// (the mask and the table take none).
torch::Tensor SmallHeadAttentionRows(const torch::Tensor& qkv_or_q, const torch::Tensor& kv, int64_t heads, int64_t N,
                                     const torch::Tensor& tokens, const torch::Tensor& bias, const torch::Tensor& mask);

// Whether SmallHeadAttentionRows computes attention of `heads` heads over
// `dim` channels in windows of N tokens for tensors of these options: the
// CPU has AVX2 and FMA, float32 on the CPU, d = dim / heads is 4, 8 or 16
// and N a multiple of 8 (and the switch below is on).
bool SmallHeadAttentionCovers(int64_t heads, int64_t dim, int64_t N, const torch::TensorOptions& options);

// The same for q, k, v [B_, h, N, d] (float32, CPU; any strides) -> [B_, h,
// N, d]: the three as one packed [B_ N, 3 h d] (a copy) through
// SmallHeadAttentionRows; undefined where that declines.
torch::Tensor SmallHeadAttention(const torch::Tensor& q, const torch::Tensor& k, const torch::Tensor& v,
                                 const torch::Tensor& bias, const torch::Tensor& mask);

// Process-wide switch (default on), for benchmarks and tests.
void SetSmallHeadAttention(bool enabled);

// Whether SmallHeadAttentionRows runs its AVX-512 kernels for windows of N
// tokens: the CPU has AVX-512 F, N is a multiple of 16 and the switch below
// is on (otherwise its AVX2 kernels; the two agree to float32 rounding, the
// horizontal sums added in another order).
bool SmallHeadAttentionUsesAvx512(int64_t N);

// Process-wide switch (default on: AVX-512 where the CPU has it), for
// benchmarks and tests.
void SetSmallHeadAttentionAvx512(bool allowed);

}  // namespace wtmvs::model
