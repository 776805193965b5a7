#include "model/functional/views.h"

#include <algorithm>

namespace wtmvs::model {

namespace {

// f [B V, C, h, w] as [B, V, C, h, w] (splitting the first dimension keeps
// f's strides, channels-last included).
std::vector<torch::Tensor> SelectViews(const torch::Tensor& f, int64_t views) {
  const torch::Tensor v5 = f.view({f.size(0) / views, views, f.size(1), f.size(2), f.size(3)});
  std::vector<torch::Tensor> out;
  for (int64_t v = 0; v < views; ++v) out.push_back(v5.select(1, v));
  return out;
}

class SplitViewsFunction : public torch::autograd::Function<SplitViewsFunction> {
 public:
  static torch::autograd::variable_list forward(torch::autograd::AutogradContext* ctx, const torch::Tensor& f,
                                                int64_t views) {
    ctx->saved_data["views"] = views;
    ctx->saved_data["sizes"] = f.sizes().vec();
    ctx->saved_data["channels_last"] = f.suggest_memory_format() == torch::MemoryFormat::ChannelsLast;
    return SelectViews(f, views);
  }

  static torch::autograd::variable_list backward(torch::autograd::AutogradContext* ctx,
                                                 torch::autograd::variable_list grads) {
    const int64_t views = ctx->saved_data["views"].toInt();
    const auto format = ctx->saved_data["channels_last"].toBool() ? torch::MemoryFormat::ChannelsLast
                                                                  : torch::MemoryFormat::Contiguous;
    // Autograd calls this with at least one view's gradient, of f's dtype and device.
    const auto defined = std::find_if(grads.begin(), grads.end(), [](const torch::Tensor& g) { return g.defined(); });
    torch::Tensor grad =
        torch::empty(ctx->saved_data["sizes"].toIntVector(), defined->options().memory_format(format));
    const std::vector<torch::Tensor> parts = SelectViews(grad, views);
    for (int64_t v = 0; v < views; ++v) {
      if (grads[v].defined()) {
        parts[v].copy_(grads[v]);
      } else {
        parts[v].zero_();
      }
    }
    return {grad, torch::Tensor()};
  }
};

}  // namespace

torch::Tensor SliceOrSelf(const torch::Tensor& t, int64_t dim, int64_t start, int64_t end) {
  return start == 0 && end >= t.size(dim) ? t : t.slice(dim, start, end);
}

torch::Tensor Crop(const torch::Tensor& t, int64_t first_dim, const std::vector<int64_t>& sizes) {
  torch::Tensor out = t;
  for (size_t i = 0; i < sizes.size(); ++i) out = SliceOrSelf(out, first_dim + static_cast<int64_t>(i), 0, sizes[i]);
  return out;
}

std::vector<torch::Tensor> SplitViews(const torch::Tensor& f, int64_t views) {
  TORCH_CHECK(f.dim() == 4 && views > 0 && f.size(0) % views == 0, "SplitViews: ", f.sizes(), " is not [B ", views,
              ", C, h, w]");
  if (!torch::GradMode::is_enabled() || !f.requires_grad()) return SelectViews(f, views);
  return SplitViewsFunction::apply(f, views);
}

}  // namespace wtmvs::model
