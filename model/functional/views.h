// Views of a tensor whose backward costs no more than it must. Autograd
// undoes a slice or select by zero-filling a tensor of the whole input's
// size (channels-first) and copying the gradient into it; for a slice that
// keeps everything, and for views that together cover the input, that fill
// and the sums of the full-size pieces are wasted.
#pragma once

#include <vector>

#include <torch/torch.h>

namespace wtmvs::model {

// t.slice(dim, start, end), or t itself when that is all of it.
torch::Tensor SliceOrSelf(const torch::Tensor& t, int64_t dim, int64_t start, int64_t end);

// t's first sizes[i] entries along dimension first_dim + i (a crop of
// padding; t itself where no padding was needed).
torch::Tensor Crop(const torch::Tensor& t, int64_t first_dim, const std::vector<int64_t>& sizes);

// The V views of f [B V, C, h, w] (view v: rows b V + v) as V x [B, C, h, w],
// views of f. Under autograd the backward writes the views' gradients into
// one tensor laid out as f (a view without a gradient gets zeros) instead of
// select's V zero-filled full-size tensors and their sum.
std::vector<torch::Tensor> SplitViews(const torch::Tensor& f, int64_t views);

}  // namespace wtmvs::model
