#include "model/functional/channels_last_conv.h"

#include <algorithm>
#include <atomic>

#include "model/functional/conv_options.h"
#include "model/functional/cpu_features.h"
#include "model/functional/optional_argument.h"
#include "model/functional/parallel_chunks.h"

#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#endif

namespace wtmvs::model {

namespace {

std::atomic<bool> g_enabled{true};

// The sizes of one convolution: input [B, H, W, Ci] and output [B, Ho, Wo, Co]
// rows (channels-last), a k x k kernel.
struct ConvShape {
  int64_t H, W, Ci, Ho, Wo, Co, k, stride, padding;
  int64_t TapsSize() const { return k * k * Ci * Co; }
};

// floor(a / b) for b > 0.
int64_t FloorDiv(int64_t a, int64_t b) { return a >= 0 ? a / b : -((-a + b - 1) / b); }

// The output columns [lo, hi) within [x0, x1) whose tap kx reads an input
// column inside the image: 0 <= xo stride + kx - padding < W.
void TapColumns(const ConvShape& s, int64_t kx, int64_t x0, int64_t x1, int64_t* lo, int64_t* hi) {
  *lo = std::max(x0, -FloorDiv(kx - s.padding, s.stride));
  *hi = std::min(x1, FloorDiv(s.W - 1 + s.padding - kx, s.stride) + 1);
}

#if defined(__x86_64__) || defined(__i386__)
// Output columns a register sum covers before it is added to the totals.
constexpr int64_t kColumnBlock = 64;

// Adds output row yo of image n into acc [k, k, Ci / 8, Co, 8] (tap, input
// channel block, output channel, the block's 8 input channels): for each tap
// and each pair of 8 input by 8 output channels, eight vector sums over the
// row's columns (an input vector times each output channel's gradient).
__attribute__((target("avx2,fma"))) void AccumulateRow(const float* x, const float* grad, const ConvShape& s,
                                                       int64_t n, int64_t yo, float* acc) {
  const float* grad_row = grad + (n * s.Ho + yo) * s.Wo * s.Co;
  for (int64_t x0 = 0; x0 < s.Wo; x0 += kColumnBlock) {
    const int64_t x1 = std::min(s.Wo, x0 + kColumnBlock);
    for (int64_t ky = 0; ky < s.k; ++ky) {
      const int64_t yi = yo * s.stride + ky - s.padding;
      if (yi < 0 || yi >= s.H) continue;
      const float* x_row = x + (n * s.H + yi) * s.W * s.Ci;
      for (int64_t kx = 0; kx < s.k; ++kx) {
        int64_t lo, hi;
        TapColumns(s, kx, x0, x1, &lo, &hi);
        if (lo >= hi) continue;
        for (int64_t cb = 0; cb < s.Ci; cb += 8) {
          float* tap = acc + (((ky * s.k + kx) * (s.Ci / 8) + cb / 8) * s.Co) * 8;
          for (int64_t co = 0; co < s.Co; co += 8) {
            __m256 sum[8];
            for (int c = 0; c < 8; ++c) sum[c] = _mm256_loadu_ps(tap + (co + c) * 8);
            const float* xp = x_row + (lo * s.stride + kx - s.padding) * s.Ci + cb;
            const float* gp = grad_row + lo * s.Co + co;
            for (int64_t xo = lo; xo < hi; ++xo, xp += s.stride * s.Ci, gp += s.Co) {
              const __m256 xv = _mm256_loadu_ps(xp);
              for (int c = 0; c < 8; ++c) sum[c] = _mm256_fmadd_ps(_mm256_broadcast_ss(gp + c), xv, sum[c]);
            }
            for (int c = 0; c < 8; ++c) _mm256_storeu_ps(tap + (co + c) * 8, sum[c]);
          }
        }
      }
    }
  }
}
#endif

// The convolution under autograd: ATen's forward; the input's gradient by
// ATen, the weight's by ConvWeightGradient, the bias's as channel sums.
class ChannelsLastConv2dFunction : public torch::autograd::Function<ChannelsLastConv2dFunction> {
 public:
  static torch::Tensor forward(torch::autograd::AutogradContext* ctx, const torch::Tensor& x,
                               const torch::Tensor& weight, const torch::Tensor& bias_or_empty, int64_t stride,
                               int64_t padding) {
    ctx->save_for_backward({x, weight});
    ctx->saved_data["stride"] = stride;
    ctx->saved_data["padding"] = padding;
    return at::convolution(x, weight, OrUndefined(bias_or_empty), {stride, stride}, {padding, padding}, {1, 1}, false,
                           {0, 0}, 1);
  }

  static torch::autograd::variable_list backward(torch::autograd::AutogradContext* ctx,
                                                 torch::autograd::variable_list grads) {
    const torch::autograd::variable_list saved = ctx->get_saved_variables();
    const torch::Tensor &x = saved[0], &weight = saved[1];
    const int64_t stride = ctx->saved_data["stride"].toInt(), padding = ctx->saved_data["padding"].toInt();
    const torch::Tensor grad = grads[0].contiguous(torch::MemoryFormat::ChannelsLast);  // [B, Co, Ho, Wo]
    torch::Tensor grad_x;
    if (ctx->needs_input_grad(0)) {
      grad_x = std::get<0>(at::convolution_backward(grad, x, weight, c10::nullopt, {stride, stride},
                                                    {padding, padding}, {1, 1}, false, {0, 0}, 1,
                                                    {true, false, false}));
    }
    torch::Tensor grad_w = ctx->needs_input_grad(1) ? ConvWeightGradient(x, grad, weight.size(2), stride, padding)
                                                    : torch::Tensor();
    torch::Tensor grad_b = ctx->needs_input_grad(2)
                               ? grad.permute({0, 2, 3, 1}).reshape({-1, grad.size(1)}).sum(0)  // rows [B Ho Wo, Co]
                               : torch::Tensor();
    return {grad_x, grad_w, grad_b, torch::Tensor(), torch::Tensor()};
  }
};

}  // namespace

void SetChannelsLastConv2d(bool enabled) { g_enabled.store(enabled); }

bool ChannelsLastConv2dCovers(const torch::Tensor& x, const torch::nn::Conv2dImpl& conv) {
  const auto& o = conv.options;
  const torch::Tensor& w = conv.weight;
  const torch::ExpandingArray<2>* padding = PaddingSizes<2>(o.padding());
  const auto& k = *o.kernel_size();
  const auto& stride = *o.stride();
  const bool shape = k[0] == k[1] && stride[0] == stride[1] && padding != nullptr && (**padding)[0] == (**padding)[1] &&
                     *o.dilation() == *torch::ExpandingArray<2>(1) && o.groups() == 1 &&
                     PadsWithZeros(o.padding_mode());
  return g_enabled.load() && CpuHasAvx2Fma() && torch::GradMode::is_enabled() && w.requires_grad() && shape &&
         x.device().is_cpu() && x.scalar_type() == torch::kFloat32 && w.scalar_type() == torch::kFloat32 &&
         x.dim() == 4 && x.size(1) == w.size(1) && x.size(1) % 8 == 0 && w.size(0) % 8 == 0 &&
         x.is_contiguous(torch::MemoryFormat::ChannelsLast);
}

torch::Tensor ChannelsLastConv2d(const torch::Tensor& x, torch::nn::Conv2dImpl& conv) {
  if (!ChannelsLastConv2dCovers(x, conv)) return conv.forward(x);
  return ChannelsLastConv2dFunction::apply(x, conv.weight, NoneAsEmpty(conv.bias, x.options()),
                                           (*conv.options.stride())[0], (**PaddingSizes<2>(conv.options.padding()))[0]);
}

torch::Tensor ConvWeightGradient(const torch::Tensor& x, const torch::Tensor& grad, int64_t kernel, int64_t stride,
                                 int64_t padding) {
  TORCH_CHECK(x.dim() == 4 && grad.dim() == 4 && x.size(0) == grad.size(0), "ConvWeightGradient: input ", x.sizes(),
              " and output gradient ", grad.sizes());
  const ConvShape s{x.size(2), x.size(3), x.size(1), grad.size(2), grad.size(3), grad.size(1), kernel, stride, padding};
  TORCH_CHECK(s.Ci % 8 == 0 && s.Co % 8 == 0 && kernel > 0 && stride > 0 && padding >= 0 &&
                  s.Ho == (s.H + 2 * padding - kernel) / stride + 1 && s.Wo == (s.W + 2 * padding - kernel) / stride + 1,
              "ConvWeightGradient: input ", x.sizes(), " and output gradient ", grad.sizes(), " for a ", kernel, "x",
              kernel, " kernel, stride ", stride, ", padding ", padding);
  TORCH_CHECK(x.scalar_type() == torch::kFloat32 && grad.scalar_type() == torch::kFloat32 && x.device().is_cpu() &&
                  grad.device().is_cpu() && x.is_contiguous(torch::MemoryFormat::ChannelsLast) &&
                  grad.is_contiguous(torch::MemoryFormat::ChannelsLast) && CpuHasAvx2Fma(),
              "ConvWeightGradient: float32 channels-last CPU tensors on a CPU with AVX2 + FMA");
#if defined(__x86_64__) || defined(__i386__)
  torch::Tensor parts = torch::zeros({ParallelChunkThreads(), s.TapsSize()}, x.options());
  const float* xp = x.data_ptr<float>();
  const float* gp = grad.data_ptr<float>();
  ParallelForChunks(x.size(0) * s.Ho, [&](int64_t t, int64_t begin, int64_t end) {
    float* acc = parts.data_ptr<float>() + t * s.TapsSize();
    for (int64_t r = begin; r < end; ++r) AccumulateRow(xp, gp, s, r / s.Ho, r % s.Ho, acc);
  });
  // [k, k, Ci / 8, Co, 8] -> [Co, Ci, k, k]
  return parts.sum(0)
      .view({kernel, kernel, s.Ci / 8, s.Co, 8})
      .permute({3, 2, 4, 0, 1})
      .reshape({s.Co, s.Ci, kernel, kernel});
#else
  return torch::Tensor();
#endif
}

}  // namespace wtmvs::model
