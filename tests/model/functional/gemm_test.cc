#include "model/functional/gemm.h"

#include <atomic>
#include <stdexcept>

#include <ATen/record_function.h>
#include <gtest/gtest.h>

#include "model/functional/flop_counter.h"

namespace wtmvs::model {
namespace {

// Restores the process-wide backend however a test ends.
struct BackendSwitch {
  explicit BackendSwitch(GemmBackend backend) { SetGemmBackend(backend); }
  ~BackendSwitch() { SetGemmBackend(GemmBackend::kBlas); }
};

// Counts, while alive, the products that ran through oneDNN
// (wtmvs::onednn_matmul) and through ATen's BLAS (aten::mm / addmm), on any
// thread: a backend that silently fell back would pass the value checks.
class ProductCounter {
 public:
  ProductCounter() {
    onednn_ = 0, blas_ = 0;
    handle_ = at::addGlobalCallback(at::RecordFunctionCallback(&OnStart));
  }
  ~ProductCounter() { at::removeCallback(handle_); }
  int onednn() const { return onednn_; }
  int blas() const { return blas_; }

 private:
  static std::unique_ptr<at::ObserverContext> OnStart(const at::RecordFunction& fn) {
    const std::string name = fn.name();
    if (name == "wtmvs::onednn_matmul") ++onednn_;
    if (name == "aten::mm" || name == "aten::addmm") ++blas_;
    return nullptr;
  }
  static inline std::atomic<int> onednn_{0}, blas_{0};
  at::CallbackHandle handle_;
};

double MaxRelative(const torch::Tensor& a, const torch::Tensor& b) {
  return ((a - b).abs().max() / b.abs().max()).item<double>();
}

// A linear and its three gradients under `backend`, for x [.., K].
struct LinearResult {
  torch::Tensor y, grad_x, grad_w, grad_b;
};
LinearResult RunLinear(GemmBackend backend, const torch::Tensor& x0, const torch::Tensor& w0, const torch::Tensor& b0,
                       const torch::Tensor& grad_y) {
  BackendSwitch use(backend);
  const torch::Tensor x = x0.clone().requires_grad_(), w = w0.clone().requires_grad_(),
                      b = b0.clone().requires_grad_();
  const torch::Tensor y = GemmLinear(x, w, b);
  y.backward(grad_y);
  return {y.detach(), x.grad(), w.grad(), b.grad()};
}

// The BLAS backend is ATen's own linear and product, bitwise.
TEST(Gemm, BlasIsAtensOwn) {
  torch::manual_seed(1);
  const torch::Tensor x = torch::randn({3, 70, 32}), w = torch::randn({48, 32}), b = torch::randn({48});
  EXPECT_TRUE(torch::equal(GemmLinear(x, w, b), torch::nn::functional::linear(x, w, b)));
  const torch::Tensor a = torch::randn({40, 24}), m = torch::randn({24, 56}), rows = torch::randn({40, 1});
  EXPECT_TRUE(torch::equal(Gemm(a, m, rows), torch::addmm(rows, a, m)));
  EXPECT_TRUE(torch::equal(Gemm(a, m), torch::mm(a, m)));
}

// oneDNN's linear (fused bias) and its gradients (products of transposed
// views) against ATen's, to float32 summation order.
TEST(Gemm, OneDnnLinearAndGradientsMatchAten) {
  if (!OneDnnGemmAvailable()) GTEST_SKIP() << "oneDNN's float32 matmul cannot run on this CPU / LibTorch";
  torch::manual_seed(2);
  const torch::Tensor x = torch::randn({2, 1000, 96}), w = torch::randn({40, 96}), b = torch::randn({40});
  const torch::Tensor grad_y = torch::randn({2, 1000, 40});
  const LinearResult blas = RunLinear(GemmBackend::kBlas, x, w, b, grad_y);
  LinearResult dnn;
  {
    ProductCounter products;
    dnn = RunLinear(GemmBackend::kOneDnn, x, w, b, grad_y);
    EXPECT_EQ(products.onednn(), 3);  // the forward, the input's and the weight's gradients
    EXPECT_EQ(products.blas(), 0);
  }
  EXPECT_LT(MaxRelative(dnn.y, blas.y), 1e-6);
  EXPECT_LT(MaxRelative(dnn.grad_x, blas.grad_x), 1e-6);
  EXPECT_LT(MaxRelative(dnn.grad_w, blas.grad_w), 1e-6);
  EXPECT_LT(MaxRelative(dnn.grad_b, blas.grad_b), 1e-6);
}

// A column bias [M, 1] (the 1x1x1 convolution's), a transposed left operand
// and no bias, with gradients, against torch::addmm / torch::mm.
TEST(Gemm, OneDnnColumnBiasAndTransposedOperands) {
  if (!OneDnnGemmAvailable()) GTEST_SKIP() << "oneDNN's float32 matmul cannot run on this CPU / LibTorch";
  torch::manual_seed(3);
  const torch::Tensor w0 = torch::randn({16, 8}), v0 = torch::randn({8, 5000}), bias0 = torch::randn({16, 1});
  const torch::Tensor g = torch::randn({16, 5000});
  torch::Tensor outs[2], grads[2][3];
  for (int use = 0; use < 2; ++use) {
    BackendSwitch backend(use ? GemmBackend::kOneDnn : GemmBackend::kBlas);
    ProductCounter products;
    const torch::Tensor w = w0.clone().requires_grad_(), v = v0.clone().requires_grad_(),
                        bias = bias0.clone().requires_grad_();
    outs[use] = Gemm(w, v, bias);
    outs[use].backward(g);
    grads[use][0] = w.grad(), grads[use][1] = v.grad(), grads[use][2] = bias.grad();
    EXPECT_EQ(products.onednn(), use ? 3 : 0);
    EXPECT_EQ(products.blas(), use ? 0 : 3);
  }
  EXPECT_LT(MaxRelative(outs[1], outs[0]), 1e-6);
  // The weight's and the bias's gradients sum over 5000 columns: float32
  // rounding in another order, ~sqrt(5000) ulps.
  for (int i = 0; i < 3; ++i) EXPECT_LT(MaxRelative(grads[1][i], grads[0][i]), 1e-5) << i;
  EXPECT_EQ(grads[1][2].sizes(), bias0.sizes());

  BackendSwitch dnn(GemmBackend::kOneDnn);
  const torch::Tensor at = torch::randn({300, 64}).t();  // [64, 300], a transposed view
  const torch::Tensor m = torch::randn({300, 24});
  EXPECT_LT(MaxRelative(Gemm(at, m), torch::mm(at, m)), 1e-6);
  torch::Tensor out = torch::empty({64, 24});
  GemmInto(at, m, out);
  EXPECT_LT(MaxRelative(out, torch::mm(at, m)), 1e-6);
}

// The FLOP counter sees oneDNN's products as it sees ATen's: 2 M K N.
TEST(Gemm, OneDnnProductsAreCounted) {
  if (!OneDnnGemmAvailable()) GTEST_SKIP() << "oneDNN's float32 matmul cannot run on this CPU / LibTorch";
  BackendSwitch dnn(GemmBackend::kOneDnn);
  const torch::Tensor x = torch::randn({100, 32}), w = torch::randn({64, 32}), b = torch::randn({64});
  ProductCounter products;
  FlopCounter counter;
  GemmLinear(x, w, b);                 // the fused inner product
  Gemm(x, w.t());                      // the matmul
  EXPECT_EQ(counter.flops(), 2 * 2.0 * 100 * 32 * 64);
  EXPECT_EQ(products.onednn(), 2);
  EXPECT_EQ(products.blas(), 0);
}

// Names resolve as documented; a bad name, and onednn where it cannot run,
// are errors that say what is wrong.
TEST(Gemm, ResolvesBackendNames) {
  EXPECT_EQ(ResolveGemmBackend("blas"), GemmBackend::kBlas);
  EXPECT_EQ(ResolveGemmBackend("auto"), AutoGemmBackend());
  EXPECT_STREQ(GemmBackendName(GemmBackend::kOneDnn), "onednn");
  try {
    ResolveGemmBackend("mkl");
    ADD_FAILURE() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("auto, blas or onednn"), std::string::npos) << e.what();
  }
  if (OneDnnGemmAvailable()) {
    EXPECT_EQ(ResolveGemmBackend("onednn"), GemmBackend::kOneDnn);
  } else {
    EXPECT_THROW(ResolveGemmBackend("onednn"), std::invalid_argument);
    EXPECT_EQ(AutoGemmBackend(), GemmBackend::kBlas);
  }
}

}  // namespace
}  // namespace wtmvs::model
