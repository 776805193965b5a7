#include "model/functional/flop_counter.h"

#include <atomic>
#include <stdexcept>

namespace wtmvs::model {

namespace {

std::atomic<uint64_t> g_flops{0};
std::atomic<bool> g_active{false};

std::vector<int64_t> Sizes(const c10::IValue& value) {
  if (!value.isTensor()) return {};
  const at::Tensor& t = value.toTensor();
  if (!t.defined()) return {};
  return t.sizes().vec();
}

double Numel(const std::vector<int64_t>& sizes) {
  if (sizes.empty()) return 0;
  double n = 1;
  for (int64_t s : sizes) n *= static_cast<double>(s);
  return n;
}

// [..., n, k] x [..., k, m]: 2 n k m per batch entry.
double ProductFlops(const std::vector<int64_t>& a, const std::vector<int64_t>& b) {
  if (a.size() < 2 || b.size() < 2) return 0;
  double batch = 1;
  for (size_t i = 0; i + 2 < a.size(); ++i) batch *= static_cast<double>(a[i]);
  return 2.0 * batch * a[a.size() - 2] * a[a.size() - 1] * b[b.size() - 1];
}

// aten::convolution(input, weight, bias, stride, padding, dilation, transposed, ...).
double ConvolutionFlops(const OperatorCall& call) {
  if (call.inputs.size() < 2) return 0;
  const std::vector<int64_t>&input = call.inputs[0], &weight = call.inputs[1];
  if (weight.size() < 3 || input.empty() || call.output.empty()) return 0;
  double kernel = 1;
  for (size_t i = 2; i < weight.size(); ++i) kernel *= static_cast<double>(weight[i]);
  // weight [C_out, C_in / g, k...] (transposed: [C_in, C_out / g, k...]): every
  // output value (transposed: every input value) takes weight[1] * kernel MACs.
  return 2.0 * (call.transposed ? Numel(input) : Numel(call.output)) * static_cast<double>(weight[1]) * kernel;
}

bool IsAttentionKernel(const std::string& name) {
  if (name == "wtmvs::small_head_attention") return true;  // model/functional/small_head_attention.h
  return name.rfind("aten::_scaled_dot_product_", 0) == 0 && name.find("attention") != std::string::npos &&
         name.find("backward") == std::string::npos && name.find("math") == std::string::npos;
}

bool IsCounted(const std::string& name) {
  static const char* const kNames[] = {"aten::convolution", "aten::mm", "aten::bmm", "aten::addmm", "aten::baddbmm",
                                       "aten::addbmm", "aten::grid_sampler_2d", "aten::grid_sampler_3d",
                                       "wtmvs::warped_group_correlation", "wtmvs::group_wise_correlation",
                                       "wtmvs::onednn_matmul"};
  for (const char* known : kNames) {
    if (name == known) return true;
  }
  return IsAttentionKernel(name);
}

// Inputs are only valid in the start callback: their sizes travel to the end
// callback, where the output is known, in this context.
struct CallContext : at::ObserverContext {
  OperatorCall call;
};

std::unique_ptr<at::ObserverContext> OnStart(const at::RecordFunction& fn) {
  const std::string name = fn.name();
  if (!IsCounted(name)) return nullptr;
  auto context = std::make_unique<CallContext>();
  context->call.name = name;
  const auto inputs = fn.inputs();
  for (const c10::IValue& input : inputs) context->call.inputs.push_back(Sizes(input));
  context->call.transposed = name == "aten::convolution" && inputs.size() > 6 && inputs[6].isBool() &&
                             inputs[6].toBool();
  return context;
}

void OnEnd(const at::RecordFunction& fn, at::ObserverContext* context) {
  if (context == nullptr) return;
  OperatorCall& call = static_cast<CallContext*>(context)->call;
  if (!fn.outputs().empty()) call.output = Sizes(fn.outputs()[0]);
  const double flops = OperatorFlops(call);
  if (flops > 0) g_flops.fetch_add(static_cast<uint64_t>(flops));
}

}  // namespace

double OperatorFlops(const OperatorCall& call) {
  const std::string& name = call.name;
  const auto input = [&](size_t i) { return i < call.inputs.size() ? call.inputs[i] : std::vector<int64_t>(); };
  if (name == "aten::convolution") return ConvolutionFlops(call);
  if (name == "aten::mm" || name == "aten::bmm" || name == "wtmvs::onednn_matmul") {
    return ProductFlops(input(0), input(1));
  }
  if (name == "aten::addmm" || name == "aten::baddbmm" || name == "aten::addbmm") {
    return ProductFlops(input(1), input(2));
  }
  if (IsAttentionKernel(name)) {
    // query [B, h, L, E], key [B, h, S, E], value [B, h, S, Ev].
    const std::vector<int64_t> q = input(0), k = input(1), v = input(2);
    if (q.size() < 2 || k.size() < 2 || v.size() < 2) return 0;
    const double rows = Numel(q) / static_cast<double>(q.back()), keys = static_cast<double>(k[k.size() - 2]);
    return 2.0 * rows * keys * (static_cast<double>(q.back()) + static_cast<double>(v.back()));
  }
  if (name == "aten::grid_sampler_2d") return 8.0 * Numel(call.output);
  if (name == "aten::grid_sampler_3d") return 16.0 * Numel(call.output);
  if (name == "wtmvs::warped_group_correlation") {
    // (ref [B, C, H, W], depth [B, D, H, W]): 4 bilinear MACs + 1 correlation MAC per value.
    const std::vector<int64_t> ref = input(0), depth = input(1);
    if (ref.size() != 4 || depth.size() != 4) return 0;
    return 10.0 * Numel(ref) * static_cast<double>(depth[1]);
  }
  if (name == "wtmvs::group_wise_correlation") return 2.0 * Numel(input(0));  // warped [B, C, D, H, W]: 1 MAC a value
  return 0;
}

FlopCounter::FlopCounter() {
  if (g_active.exchange(true)) throw std::logic_error("FlopCounter: another counter is alive");
  g_flops = 0;
  handle_ = at::addGlobalCallback(at::RecordFunctionCallback(&OnStart, &OnEnd).needsInputs(true).needsOutputs(true));
}

FlopCounter::~FlopCounter() {
  at::removeCallback(handle_);
  g_active = false;
}

double FlopCounter::flops() const { return static_cast<double>(g_flops.load()); }

}  // namespace wtmvs::model
