// Reading a LibTorch convolution's options the same way under LibTorch 1.x
// and 2.x.
#pragma once

#include <variant>

#include <torch/torch.h>
#include <torch/version.h>

namespace wtmvs::model {

// The explicit padding sizes of a convolution's options (null for "valid" or
// "same"): the padding is a std::variant in LibTorch 2, a c10::variant in 1.x.
template <size_t D, typename... T>
const torch::ExpandingArray<D>* PaddingSizes(const std::variant<T...>& padding) {
  return std::get_if<torch::ExpandingArray<D>>(&padding);
}
#if TORCH_VERSION_MAJOR < 2
template <size_t D, typename... T>
const torch::ExpandingArray<D>* PaddingSizes(const c10::variant<T...>& padding) {
  return c10::get_if<torch::ExpandingArray<D>>(&padding);
}
#endif

// Whether a convolution's padding mode is zeros.
template <typename... T>
bool PadsWithZeros(const std::variant<T...>& mode) {
  return std::holds_alternative<torch::enumtype::kZeros>(mode);
}
#if TORCH_VERSION_MAJOR < 2
template <typename... T>
bool PadsWithZeros(const c10::variant<T...>& mode) {
  return c10::holds_alternative<torch::enumtype::kZeros>(mode);
}
#endif

}  // namespace wtmvs::model
