// Window attention for heads of few channels, on CPUs with AVX2 and FMA, at
// inference and in training (its own backward kernel). WET's heads have 4 channels (32 over 8 heads) and the Cost
// Transformer's 16, where LibTorch's flash-attention kernel spends ~3.6 ns
// a score on blocking around products of 4 multiply-adds; here each
// (window, head) pair computes the scores of four queries at a time as a
// register-tiled product (each loaded key vector serves the four), then each
// row's softmax (exp by a polynomial, ~2 ulp) and the weighted sum of the
// values. Under autograd it also keeps each query's log-sum-exp, and the
// backward recomputes the softmax from it (flash attention's recomputation:
// no [B_, h, N, N] tensor is kept for the backward pass; each thread holds
// one pair's [N, N] softmax and its gradient while it works on that pair).
#pragma once

#include <torch/torch.h>

namespace wtmvs::model {

// softmax(q k^T / sqrt(d) + bias + mask) v for q, k, v [B_, h, N, d]
// (float32, CPU), bias [h, N, N] (may be undefined), mask [nW, N, N] added
// to window b as mask[b % nW] (may be undefined) -> [B_, h, N, d].
// Undefined (nothing computed) unless the CPU has AVX2 and FMA, d is 4, 8 or
// 16 and N is a multiple of 8; the caller then takes its own path. Under
// autograd differentiable in q, k, v and bias (the mask must not need a
// gradient).
torch::Tensor SmallHeadAttention(const torch::Tensor& q, const torch::Tensor& k, const torch::Tensor& v,
                                 const torch::Tensor& bias, const torch::Tensor& mask);

// Process-wide switch (default on), for benchmarks and tests.
void SetSmallHeadAttention(bool enabled);

}  // namespace wtmvs::model
