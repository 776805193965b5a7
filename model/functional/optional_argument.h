// An optional tensor passed to one of the project's custom autograd functions
// (torch::autograd::Function::apply): an empty tensor stands for "none".
#pragma once

#include <torch/torch.h>

namespace wtmvs::model {

// t, or an empty tensor of `options` where t is undefined.
inline torch::Tensor NoneAsEmpty(const torch::Tensor& t, const torch::TensorOptions& options) {
  return t.defined() ? t : torch::empty({0}, options);
}

// An empty tensor (NoneAsEmpty's "none") as undefined, anything else as it is.
inline torch::Tensor OrUndefined(const torch::Tensor& t) { return t.numel() > 0 ? t : torch::Tensor(); }

}  // namespace wtmvs::model
