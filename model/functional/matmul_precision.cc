#include "model/functional/matmul_precision.h"

#include <atomic>
#include <fstream>
#include <sstream>

#include "model/functional/gemm.h"

namespace wtmvs::model {
namespace {

std::atomic<MatmulPrecision> g_precision{MatmulPrecision::kFloat32};

bool ReadCpuBFloat16Flag() {
  std::ifstream cpuinfo("/proc/cpuinfo");
  std::string line;
  while (std::getline(cpuinfo, line)) {
    if (line.rfind("flags", 0) != 0) continue;
    std::istringstream flags(line.substr(line.find(':') + 1));
    std::string flag;
    while (flags >> flag) {
      if (flag == "amx_bf16" || flag == "avx512_bf16") return true;
    }
    return false;  // the first processor's flags speak for all
  }
  return false;
}

}  // namespace

bool MultipliesInBFloat16(const torch::Tensor& t) {
  return g_precision.load(std::memory_order_relaxed) == MatmulPrecision::kBFloat16 &&
         t.scalar_type() == torch::kFloat32;
}

void SetMatmulPrecision(MatmulPrecision precision) { g_precision.store(precision); }

MatmulPrecision GetMatmulPrecision() { return g_precision.load(); }

const char* MatmulPrecisionName(MatmulPrecision precision) {
  return precision == MatmulPrecision::kBFloat16 ? "bf16" : "fp32";
}

bool CpuHasNativeBFloat16() {
  static const bool has = ReadCpuBFloat16Flag();  // read once per process
  return has;
}

torch::Tensor PrecisionMatmul(const torch::Tensor& a, const torch::Tensor& b) {
  if (!MultipliesInBFloat16(a)) return torch::matmul(a, b);
  return torch::matmul(a.to(torch::kBFloat16), b.to(torch::kBFloat16)).to(torch::kFloat32);
}

torch::Tensor PrecisionLinear(const torch::Tensor& x, const torch::Tensor& weight, const torch::Tensor& bias) {
  namespace F = torch::nn::functional;
  if (!MultipliesInBFloat16(x)) return GemmLinear(x, weight, bias);  // F::linear, or oneDNN's
  const torch::Tensor y = F::linear(x.to(torch::kBFloat16), weight.to(torch::kBFloat16));
  return bias.defined() ? y.to(torch::kFloat32) + bias : y.to(torch::kFloat32);
}

torch::Tensor PrecisionLinear(const torch::Tensor& x, const torch::nn::Linear& linear) {
  return PrecisionLinear(x, linear->weight, linear->bias);
}

}  // namespace wtmvs::model
