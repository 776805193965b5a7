// GELU (the exact, erf form) and its derivative in one pass, for the
// residual MLP's backward (window_attention.cc: fc2(GELU(h)) keeps h only).
#pragma once

#include <torch/torch.h>

namespace wtmvs::model {

// Returns GELU(h) and multiplies grad by GELU'(h) in place, in one pass over
// h (one e^(-h^2 / 2) per element serves erf and the Gaussian):
// GELU(x) = x Phi(x), GELU'(x) = Phi(x) + x phi(x). h and grad: the same
// sizes, contiguous float32 on the CPU (otherwise, and on a CPU without
// AVX2 + FMA, ATen's gelu and gelu_backward, the same values to rounding).
// erf by Abramowitz and Stegun 7.1.26 (|error| <= 1.5e-7, avx2_math.h).
torch::Tensor GeluWithBackward(const torch::Tensor& h, torch::Tensor& grad);

// GELU(h) by the same arithmetic (the residual MLP's forward in training, so
// that its backward's recomputed GELU(h) is the forward's, bitwise); other
// inputs: ATen's gelu.
torch::Tensor Gelu(const torch::Tensor& h);

}  // namespace wtmvs::model
