#include "model/functional/gemm.h"

#include <atomic>
#include <stdexcept>

#include <ATen/Context.h>
#include <ATen/core/dispatch/Dispatcher.h>
#include <ATen/record_function.h>

#include "model/functional/optional_argument.h"

namespace at::native {
// oneDNN's matmul in LibTorch (aten/src/ATen/native/mkldnn/Matmul.h, not
// installed with the headers): result = beta result + alpha mat1 mat2. Weak:
// a LibTorch without it leaves this null and the BLAS backend runs.
__attribute__((weak)) void mkldnn_matmul(const at::Tensor& mat1, const at::Tensor& mat2, const at::Tensor& result,
                                         float beta, float alpha);
}  // namespace at::native

namespace wtmvs::model {
namespace {

std::atomic<GemmBackend> g_backend{GemmBackend::kBlas};

bool CpuHasOneDnnFloat32Isa() {
#if defined(__x86_64__) || defined(__i386__)
  return __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw") &&
         __builtin_cpu_supports("avx512vl") && __builtin_cpu_supports("avx512dq");
#else
  return false;
#endif
}

// Whether this LibTorch's oneDNN matmul takes float32 operands: a 4 x 6 x 5
// product against ATen's (LibTorch 1.13's refused anything but bfloat16).
bool OneDnnMatmulTakesFloat32() {
  try {
    torch::NoGradGuard no_grad;
    const torch::Tensor a = torch::arange(24, torch::kFloat32).view({4, 6}), b = torch::ones({6, 5});
    torch::Tensor out = torch::empty({4, 5});
    at::native::mkldnn_matmul(a, b, out, 0.f, 1.f);
    return torch::equal(out, torch::mm(a, b));
  } catch (const std::exception&) {
    return false;
  }
}

bool CpuIsIntel() {
#if defined(__x86_64__) || defined(__i386__)
  return __builtin_cpu_is("intel");
#else
  return false;
#endif
}

// Throws std::invalid_argument unless OneDnnGemmAvailable().
void RequireOneDnn() {
  if (OneDnnGemmAvailable()) return;
  throw std::invalid_argument("gemm_backend onednn: oneDNN's float32 matmul cannot run here (it needs a LibTorch "
                              "built with oneDNN whose matmul takes float32, and a CPU with AVX-512 F/BW/VL/DQ)");
}

// Whether a product of these operands goes to oneDNN now.
bool UsesOneDnn(const torch::Tensor& a, const torch::Tensor& b) {
  return g_backend.load(std::memory_order_relaxed) == GemmBackend::kOneDnn && a.device().is_cpu() &&
         a.scalar_type() == torch::kFloat32 && b.scalar_type() == torch::kFloat32 && a.numel() > 0 && b.numel() > 0;
}

// oneDNN's inner product with its bias fused (mkldnn::_linear_pointwise, x
// [M, K] and weight [N, K] dense, bias [N]; attr "none": no activation).
// Null where this LibTorch has no such operator.
using LinearPointwise = at::Tensor(const at::Tensor&, const at::Tensor&, const c10::optional<at::Tensor>&,
                                   c10::string_view, c10::List<c10::optional<at::Scalar>>,
                                   c10::optional<c10::string_view>);
const c10::TypedOperatorHandle<LinearPointwise>* FusedBiasLinear() {
  static const c10::optional<c10::TypedOperatorHandle<LinearPointwise>> op =
      []() -> c10::optional<c10::TypedOperatorHandle<LinearPointwise>> {
    const auto handle = c10::Dispatcher::singleton().findSchema({"mkldnn::_linear_pointwise", ""});
    if (!handle.has_value()) return c10::nullopt;
    return handle->typed<LinearPointwise>();
  }();
  return op.has_value() ? &*op : nullptr;
}

// out = a b + bias (bias undefined, [N], [1, N] or [M, 1]), no autograd. On
// oneDNN a row bias with a contiguous and b a transposed contiguous weight
// (a linear) takes the fused inner product; else the matmul, then the bias
// added (its sum post-op, with the bias copied into out first, measured
// slower than the add: 2.0 against 1.4 ms for [20480, 32] x [32, 128]).
torch::Tensor Product(const torch::Tensor& a, const torch::Tensor& b, const torch::Tensor& bias) {
  if (!UsesOneDnn(a, b)) return bias.defined() ? torch::addmm(bias, a, b) : torch::mm(a, b);
  const bool row_bias = bias.defined() && bias.numel() == b.size(1) && bias.size(-1) == b.size(1);
  if (row_bias && a.is_contiguous() && b.t().is_contiguous() && bias.scalar_type() == torch::kFloat32 &&
      FusedBiasLinear() != nullptr) {
    RECORD_FUNCTION("wtmvs::onednn_matmul", std::vector<c10::IValue>({a, b}));  // FlopCounter, traces
    return FusedBiasLinear()->call(a, b.t(), bias.reshape({-1}).contiguous(), "none",
                                   c10::List<c10::optional<at::Scalar>>(), c10::nullopt);
  }
  torch::Tensor out = torch::empty({a.size(0), b.size(1)}, a.options());
  GemmInto(a, b, out);
  if (bias.defined()) out.add_(bias);
  return out;
}

// a b + bias with gradients grad_a = g b^T, grad_b = a^T g and the bias's the
// sum of g over the dimension it is broadcast along, all through Product.
class GemmFunction : public torch::autograd::Function<GemmFunction> {
 public:
  static torch::Tensor forward(torch::autograd::AutogradContext* ctx, const torch::Tensor& a, const torch::Tensor& b,
                               const torch::Tensor& bias_or_empty) {
    const torch::Tensor bias = OrUndefined(bias_or_empty);
    ctx->save_for_backward({a, b});
    ctx->saved_data["bias_rows"] = bias.defined() && bias.dim() == 2 && bias.size(1) == 1;  // [M, 1]
    return Product(a, b, bias);
  }

  static torch::autograd::variable_list backward(torch::autograd::AutogradContext* ctx,
                                                 torch::autograd::variable_list grads) {
    const torch::autograd::variable_list s = ctx->get_saved_variables();
    const torch::Tensor &a = s[0], &b = s[1], &g = grads[0];  // g [M, N]
    torch::Tensor grad_bias;
    if (ctx->needs_input_grad(2)) {
      grad_bias = ctx->saved_data["bias_rows"].toBool() ? g.sum(1, true) : g.sum(0);
    }
    return {ctx->needs_input_grad(0) ? Product(g, b.t(), {}) : torch::Tensor(),
            ctx->needs_input_grad(1) ? Product(a.t(), g, {}) : torch::Tensor(), grad_bias};
  }
};

}  // namespace

void SetGemmBackend(GemmBackend backend) {
  if (backend == GemmBackend::kOneDnn) RequireOneDnn();
  g_backend.store(backend);
}

GemmBackend GetGemmBackend() { return g_backend.load(); }

const char* GemmBackendName(GemmBackend backend) { return backend == GemmBackend::kOneDnn ? "onednn" : "blas"; }

bool OneDnnGemmAvailable() {
  static const bool available = &at::native::mkldnn_matmul != nullptr && at::hasMKLDNN() &&
                                CpuHasOneDnnFloat32Isa() && OneDnnMatmulTakesFloat32();
  return available && at::globalContext().userEnabledMkldnn();
}

GemmBackend AutoGemmBackend() {
  return OneDnnGemmAvailable() && !CpuIsIntel() ? GemmBackend::kOneDnn : GemmBackend::kBlas;
}

GemmBackend ResolveGemmBackend(const std::string& name) {
  if (name == "auto") return AutoGemmBackend();
  if (name == "blas") return GemmBackend::kBlas;
  if (name == "onednn") {
    RequireOneDnn();
    return GemmBackend::kOneDnn;
  }
  throw std::invalid_argument("gemm_backend must be auto, blas or onednn, got '" + name + "'");
}

void GemmInto(const torch::Tensor& a, const torch::Tensor& b, torch::Tensor& out) {
  TORCH_CHECK(a.dim() == 2 && b.dim() == 2 && out.dim() == 2 && a.size(1) == b.size(0) &&
                  out.size(0) == a.size(0) && out.size(1) == b.size(1),
              "GemmInto: shapes ", a.sizes(), " x ", b.sizes(), " -> ", out.sizes());
  if (!UsesOneDnn(a, b) || !out.is_contiguous()) {
    torch::mm_out(out, a, b);
    return;
  }
  RECORD_FUNCTION("wtmvs::onednn_matmul", std::vector<c10::IValue>({a, b}));  // FlopCounter, traces
  at::native::mkldnn_matmul(a, b, out, 0.f, 1.f);
}

torch::Tensor Gemm(const torch::Tensor& a, const torch::Tensor& b, const torch::Tensor& bias) {
  const bool grad = torch::GradMode::is_enabled() &&
                    (a.requires_grad() || b.requires_grad() || (bias.defined() && bias.requires_grad()));
  // BLAS takes ATen's own autograd (Product's torch::addmm / torch::mm).
  if (!grad || !UsesOneDnn(a, b)) return Product(a, b, bias);
  return GemmFunction::apply(a, b, NoneAsEmpty(bias, a.options()));
}

torch::Tensor GemmLinear(const torch::Tensor& x, const torch::Tensor& weight, const torch::Tensor& bias) {
  if (!UsesOneDnn(x, weight)) return torch::nn::functional::linear(x, weight, bias);
  std::vector<int64_t> sizes = x.sizes().vec();  // [..., K] -> [..., N]
  sizes.back() = weight.size(0);
  return Gemm(x.reshape({-1, x.size(-1)}), weight.t(), bias).view(sizes);
}

}  // namespace wtmvs::model
