// Views of a tensor whose backward costs no more than it must. Autograd
// undoes a slice or select by zero-filling a tensor of the whole input's
// size (channels-first) and copying the gradient into it; for a slice that
// keeps everything, and for views that together cover the input, that fill
// and the sums of the full-size pieces are wasted.
#pragma once

#include <vector>

#include <torch/torch.h>

namespace wtmvs::model {

// t's first `length` entries along `dim`: t itself when that is all of it
// (crops of padding that was not needed), else t.slice(dim, 0, length).
torch::Tensor Leading(const torch::Tensor& t, int64_t dim, int64_t length);

// The V views of f [B V, C, h, w] (view v: rows b V + v) as V x [B, C, h, w],
// views of f. Under autograd the backward writes the views' gradients into
// one tensor laid out as f (a view without a gradient gets zeros) instead of
// select's V zero-filled full-size tensors and their sum.
std::vector<torch::Tensor> SplitViews(const torch::Tensor& f, int64_t views);

}  // namespace wtmvs::model
