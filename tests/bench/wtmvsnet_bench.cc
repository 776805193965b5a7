// Per-block time and peak memory of WT-MVSNet on this machine.
//
//   wtmvsnet_bench [--preset paper|tiny] [--height 512] [--width 640]
//                  [--views 5] [--reps 3] [--threads 0] [--regularizer ct|cnn3d]
//                  [--wet 1] [--ncc 0] [--backward 0]
//                  [--fused both] [--precision fp32] [--blocks 1]
//                  [--attention fused|avx2|widths|sdpa|explicit]
//                  [--keep_freed_memory 1]
//                  [--device cpu|cuda] [--trace FILE] [--pointwise 1]
//                  [--gemm auto]
// (--ncc N: the NCC cost channel over N x N patches, WtMvsNetOptions::ncc_window;
//  --fused 0|1|2|3|both|aggregation|vectorised: warp + correlation unfused
//  (0), fused (1, model/functional/warped_correlation.h), fused and
//  accumulating the cost volume's view-weighted sums without per-source
//  volumes (2, the default path), 2 with the kernel's portable rows only
//  (3: no AVX2 rows), or two back to back in one run with the ratio printed
//  (both: 0 and 2; aggregation: 1 and 2; vectorised: 3 and 2);
//  --precision fp32|bf16|both: the transformer matmuls' precision (model/
//  functional/matmul_precision.h), both back to back with the ratio;
//  --gemm auto|blas|onednn|both: the float32 products' library (model/
//  functional/gemm.h; the peak below is measured through it), both: blas
//  and onednn, the full passes alternated pass by pass, with the ratio (the
//  peak RSS of either then holds what the other left: compare RSS across
//  processes);
//  --blocks 0: only the full passes; --attention explicit: window attention
//  without at::scaled_dot_product_attention, model/window_attention.h;
//  sdpa: with it for every head width (fused, the default, takes model/
//  functional/small_head_attention.h for heads of 4, 8 or 16 channels, with
//  AVX-512 where the CPU has it; avx2: that kernel at AVX2's width only;
//  widths: avx2 and AVX-512 alternated pass by pass, with the ratio);
//  --device cuda: the full passes on the GPU, timed after a synchronisation,
//  with the caching allocator's peak of GPU memory; blocks, FLOP rates and
//  the matmul peak are CPU-only and skipped; --trace FILE: one more full pass
//  of the last variant under LibTorch's profiler, written as a Chrome trace
//  with each operator's input shapes and the allocator's events ([memory],
//  with the running total: what is live at the peak, and which operator
//  allocated it, can be read from it): the network's blocks are named scopes
//  (wtmvs::fpn, wtmvs::stage2, wtmvs::regularizer, ...), and each backward
//  node's sequence number leads to the forward operator, hence the block,
//  that made it: tests/bench/trace_summary.py FILE sums the self time so;
//  --pointwise 0: training's kernel-1 convolutions on oneDNN instead of as
//  products, model/functional/pointwise_conv.h)
//
// Blocks are timed inside one full forward pass (after a warm-up pass) with
// the network's own inputs; peak RSS is VmHWM, reset before the timed pass;
// "live" is the peak of tensor memory held at once (model/functional/
// memory_tracker.h: what the network needs, without the C library's free
// lists), counted in each warm-up run.
// FLOPs (model/functional/flop_counter.h: convolutions, matrix products,
// attention, bilinear sampling; element-wise work not counted) are counted
// in each warm-up run and shown as GFLOP, GFLOP/s and the share of this
// machine's peak, measured first as a 2048^3 float32 (and, where the CPU has
// native bfloat16, bfloat16) matrix product on the same threads.
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <functional>
#include <map>
#include <optional>
#include <set>
#include <stdexcept>
#include <string>
#include <tuple>

#include <torch/csrc/autograd/profiler_kineto.h>
#include <torch/torch.h>
#ifdef WTMVS_TORCH_HAS_CUDA  // set by CMake where LibTorch ships libc10_cuda
#include <c10/cuda/CUDACachingAllocator.h>
#endif

#include "model/functional/cpu_features.h"
#include "model/functional/flop_counter.h"
#include "model/functional/gemm.h"
#include "model/functional/matmul_precision.h"
#include "model/functional/memory_tracker.h"
#include "model/functional/pointwise_conv.h"
#include "model/functional/small_head_attention.h"
#include "model/functional/warped_correlation.h"
#include "model/functional/warping.h"
#include "model/losses.h"
#include "model/runtime.h"
#include "model/wtmvsnet.h"

namespace {

using Clock = std::chrono::steady_clock;

double PeakRssMb() {
  std::ifstream status("/proc/self/status");
  std::string line;
  while (std::getline(status, line)) {
    if (line.rfind("VmHWM:", 0) == 0) return std::stod(line.substr(6)) / 1024.0;
  }
  return -1;
}

void ResetPeakRss() { std::ofstream("/proc/self/clear_refs") << "5"; }

// Peak GPU memory held by the caching allocator since the last reset, in MB
// (-1 where this LibTorch has no CUDA).
// The GPU a device names ("cuda" alone: the first).
c10::DeviceIndex GpuIndex(const torch::Device& device) { return device.has_index() ? device.index() : 0; }

double CudaPeakMb(const torch::Device& device) {
#ifdef WTMVS_TORCH_HAS_CUDA
  const auto stats = c10::cuda::CUDACachingAllocator::getDeviceStats(GpuIndex(device));
  return stats.allocated_bytes[0].peak / 1048576.0;  // [0]: the aggregate over pool kinds
#else
  (void)device;
  return -1;
#endif
}

void ResetCudaPeak(const torch::Device& device) {
#ifdef WTMVS_TORCH_HAS_CUDA
  c10::cuda::CUDACachingAllocator::resetPeakStats(GpuIndex(device));
#else
  (void)device;
#endif
}

template <typename Fn>
double Seconds(Fn fn) {
  const auto t0 = Clock::now();
  fn();
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// GFLOP/s of a 2048^3 matrix product in `dtype` (float32 through the set
// GemmBackend), best of 3 after a warm-up.
double MatmulPeakGflops(torch::ScalarType dtype) {
  const int64_t n = 2048;
  const torch::Tensor a = torch::randn({n, n}).to(dtype), b = torch::randn({n, n}).to(dtype);
  const auto product = [&] { return dtype == torch::kFloat32 ? wtmvs::model::Gemm(a, b) : torch::mm(a, b); };
  product();
  double best = 1e30;
  for (int r = 0; r < 3; ++r) best = std::min(best, Seconds(product));
  return 2.0 * n * n * n / best / 1e9;
}

}  // namespace

int main(int argc, char** argv) {
  std::map<std::string, std::string> args = {{"preset", "paper"}, {"height", "512"}, {"width", "640"},
                                             {"views", "5"},      {"reps", "3"},      {"threads", "0"},
                                             {"regularizer", "ct"}, {"wet", "1"},    {"backward", "0"},
                                             {"ncc", "0"},        {"fused", "both"}, {"precision", "fp32"},
                                             {"blocks", "1"},     {"attention", "fused"},
                                             {"keep_freed_memory", "1"}, {"device", "cpu"}, {"trace", ""},
                                             {"pointwise", "1"}, {"gemm", "auto"}};
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string key = std::string(argv[i]).substr(2);
    if (!args.count(key)) {
      std::fprintf(stderr, "unknown option %s\n", argv[i]);
      return 2;
    }
    args[key] = argv[i + 1];
  }
  using namespace wtmvs::model;
  const std::string attention = args["attention"];
  if (attention != "fused" && attention != "avx2" && attention != "widths" && attention != "sdpa" &&
      attention != "explicit") {
    std::fprintf(stderr, "--attention must be fused, avx2, widths, sdpa or explicit, got %s\n", attention.c_str());
    return 2;
  }
  SetFusedAttention(attention != "explicit");
  // The small-head kernel's width is set per variant below.
  SetSmallHeadAttention(attention == "fused" || attention == "avx2" || attention == "widths");
  SetPointwiseConv3dAsProduct(args["pointwise"] != "0");
  RuntimeOptions runtime;
  runtime.num_threads = std::stoi(args["threads"]);
  runtime.keep_freed_memory = args["keep_freed_memory"] != "0";
  runtime.device = args["device"];  // before any seed: it loads the CUDA backend
  runtime.gemm_backend = args["gemm"] == "both" ? "auto" : args["gemm"];
  torch::Device device = torch::kCPU;
  try {
    device = ConfigureRuntime(runtime);
  } catch (const std::invalid_argument& error) {
    std::fprintf(stderr, "--device %s: %s\n", args["device"].c_str(), error.what());
    return 2;
  }
  WtMvsNetOptions options = args["preset"] == "tiny" ? WtMvsNetOptions::Tiny() : WtMvsNetOptions::Paper();
  options.regularizer = ParseRegularizer(args["regularizer"]);
  options.use_wet = args["wet"] != "0";
  options.ncc_window = std::stoi(args["ncc"]);
  options.Check();
  const int64_t H = std::stoi(args["height"]), W = std::stoi(args["width"]), V = std::stoi(args["views"]);
  const int reps = std::stoi(args["reps"]);
  const bool backward = args["backward"] != "0";
  torch::manual_seed(0);
  WtMvsNet net(options);
  int64_t params = 0;
  for (const auto& p : net->parameters()) params += p.numel();

  // Inputs: cameras on a line looking at a plane 5 units away.
  torch::Tensor images = torch::rand({1, V, 3, H, W});
  torch::Tensor K = torch::zeros({1, V, 3, 3}), E = torch::eye(4).repeat({1, V, 1, 1});
  for (int64_t v = 0; v < V; ++v) {
    K[0][v][0][0] = 0.8 * W;
    K[0][v][1][1] = 0.8 * W;
    K[0][v][0][2] = W / 2.0;
    K[0][v][1][2] = H / 2.0;
    K[0][v][2][2] = 1;
    E[0][v][0][3] = -0.1 * v;
  }
  torch::Tensor dmin = torch::tensor({4.f}), dmax = torch::tensor({6.f});
  const bool on_cuda = device.is_cuda();
  if (on_cuda) {
    net->to(device);
    images = images.to(device), K = K.to(device), E = E.to(device), dmin = dmin.to(device), dmax = dmax.to(device);
  }
  // Wall time of fn, the GPU's queue drained before the clock stops.
  const auto timed = [&](const std::function<void()>& fn) {
    return Seconds([&] {
      fn();
      if (on_cuda) torch::cuda::synchronize();
    });
  };
  std::printf("%s, preset %s (%s, WET %s, NCC %d), %.2f M parameters, %lldx%lld, %lld views, %s\n",
              DescribeRuntime().c_str(), args["preset"].c_str(), RegularizerName(options.regularizer),
              options.use_wet ? "on" : "off", options.ncc_window, params / 1e6, static_cast<long long>(H), static_cast<long long>(W),
              static_cast<long long>(V), backward ? "forward + backward" : "inference (no grad)");
  if (on_cuda) std::printf("device %s\n", args["device"].c_str());

  // The CPU's matmul peak (not measured for a GPU run: its share is not printed).
  const double peak_fp32 = on_cuda ? 0 : MatmulPeakGflops(torch::kFloat32);
  const bool has_bf16 = !on_cuda && CpuHasNativeBFloat16();
  const double peak_bf16 = has_bf16 ? MatmulPeakGflops(torch::kBFloat16) : 0;
  if (!on_cuda) {
    std::printf("machine peak (2048^3 matmul): %.0f GFLOP/s float32", peak_fp32);
    if (has_bf16) std::printf(", %.0f GFLOP/s bfloat16", peak_bf16);
    std::printf("\n");
  }
  // "GFLOP, GFLOP/s, share of the float32 peak" of `flops` done in `seconds`.
  auto flop_columns = [&](double flops, double seconds) {
    char text[96];
    if (peak_fp32 <= 0) {
      std::snprintf(text, sizeof(text), "%8.2f GFLOP %7.1f GFLOP/s", flops / 1e9, flops / 1e9 / seconds);
      return std::string(text);
    }
    std::snprintf(text, sizeof(text), "%8.2f GFLOP %7.1f GFLOP/s %5.1f %% of peak", flops / 1e9,
                  flops / 1e9 / seconds, 100.0 * flops / 1e9 / seconds / peak_fp32);
    return std::string(text);
  };

  // Full passes, for each kernel setting asked for; r = 0 is the warm-up.
  // Modes: 0 unfused, 1 fused warp + correlation with separate per-source
  // volumes, 2 (default) fused kernel accumulating the view-weighted sums,
  // 3 as 2 with the portable rows only.
  std::vector<int> modes;
  if (args["fused"] == "both") modes = {0, 2};
  else if (args["fused"] == "aggregation") modes = {1, 2};
  else if (args["fused"] == "vectorised") modes = {3, 2};
  else modes = {std::stoi(args["fused"])};
  const auto set_mode = [](int mode) {
    SetFusedWarpCorrelation(mode >= 1);
    SetFusedViewAggregation(mode >= 2);
    SetVectorisedWarpCorrelation(mode != 3);
  };
  const char* const mode_names[] = {"unfused warp + correlation", "fused warp + correlation",
                                    "fused warp + correlation + view sums",
                                    "fused warp + correlation + view sums, portable rows"};
  // Transformer matmul precisions: fp32, bf16 or both (the full pass and the
  // WET / regularizer blocks run in each).
  std::vector<MatmulPrecision> precisions;
  if (args["precision"] != "bf16") precisions.push_back(MatmulPrecision::kFloat32);
  if (args["precision"] != "fp32") precisions.push_back(MatmulPrecision::kBFloat16);
  // Float32 product libraries: the one set, or blas and onednn (both).
  std::vector<GemmBackend> backends = {GetGemmBackend()};
  if (args["gemm"] == "both") {
    try {
      backends = {GemmBackend::kBlas, ResolveGemmBackend("onednn")};
    } catch (const std::invalid_argument& error) {
      std::fprintf(stderr, "--gemm both: %s\n", error.what());
      return 2;
    }
  }
  // Small-head attention widths: AVX-512 where it runs (true), or AVX2 and
  // AVX-512 alternated (widths).
  std::vector<bool> widths = {attention != "avx2"};
  if (attention == "widths") {
    if (!CpuHasAvx512F()) {
      std::fprintf(stderr, "--attention widths: this CPU has no AVX-512 F\n");
      return 2;
    }
    widths = {false, true};
  }
  using Variant = std::tuple<int, MatmulPrecision, GemmBackend, bool>;
  std::vector<Variant> variants;
  for (const MatmulPrecision precision : precisions) {
    for (int mode : modes) {
      for (const GemmBackend backend : backends) {
        for (const bool avx512 : widths) variants.emplace_back(mode, precision, backend, avx512);
      }
    }
  }
  const size_t alternated = backends.size() * widths.size();  // variants run rep by rep in turn
  // One full pass: forward and the training loss's backward with --backward
  // 1, the forward without autograd otherwise.
  const auto full_pass = [&] {
    if (backward) {
      net->train();
      const WtMvsNetOutput out = net->forward(images, K, E, dmin, dmax);
      torch::Tensor gt = torch::full({1, V, H, W}, 5.f, images.options());
      WtMvsNetLoss(out, gt, K, E, LossOptions()).total.backward();
    } else {
      net->eval();
      torch::NoGradGuard no_grad;
      net->forward(images, K, E, dmin, dmax);
    }
  };
  // Each variant's passes; with two product libraries or attention widths,
  // each rep runs each (alternated, so that the machine's drift falls on all alike).
  struct Runs {
    std::vector<double> totals, peaks, gpu_peaks;
    double pass_flops = 0;
    int64_t pass_live = 0;
  };
  std::map<Variant, Runs> runs;
  const auto median = [&](const Variant& variant) {  // after the sort below
    const std::vector<double>& totals = runs.at(variant).totals;
    return totals[totals.size() / 2];
  };
  const auto run_variant = [&](const Variant& variant, int r) {
    const auto& [mode, precision, backend, avx512] = variant;
    set_mode(mode);
    SetMatmulPrecision(precision);
    SetGemmBackend(backend);
    SetSmallHeadAttentionAvx512(avx512);
    Runs& v = runs[variant];
    ResetPeakRss();
    if (on_cuda) ResetCudaPeak(device);
    std::optional<FlopCounter> counter;
    std::optional<LiveMemoryTracker> memory;
    if (r == 0) counter.emplace(), memory.emplace();
    const double t = timed(full_pass);
    if (r == 0) v.pass_flops = counter->flops(), v.pass_live = memory->peak_bytes();
    if (r > 0) {
      v.totals.push_back(t);
      v.peaks.push_back(PeakRssMb());
      if (on_cuda) v.gpu_peaks.push_back(CudaPeakMb(device));
    }
  };
  for (size_t group = 0; group < variants.size(); group += alternated) {
    for (int r = 0; r <= reps; ++r) {
      for (size_t b = 0; b < alternated; ++b) run_variant(variants[group + b], r);
    }
  }
  for (const Variant& variant : variants) {
    const auto& [mode, precision, backend, avx512] = variant;
    Runs& v = runs[variant];
    std::sort(v.totals.begin(), v.totals.end());
    std::printf("full pass (%s, %s matmuls, %s products%s): median %.2f s (min %.2f) over %d runs, peak RSS %.0f MB, "
                "live %.0f MB\n",
                mode_names[mode], MatmulPrecisionName(precision), GemmBackendName(backend),
                widths.size() == 2 ? (avx512 ? ", AVX-512 attention" : ", AVX2 attention") : "",
                median(variant), v.totals[0], reps, *std::max_element(v.peaks.begin(), v.peaks.end()),
                v.pass_live / 1048576.0);
    if (on_cuda) std::printf("  peak GPU memory (caching allocator): %.0f MB\n", *std::max_element(v.gpu_peaks.begin(), v.gpu_peaks.end()));
    std::printf("  per reference view: %s\n", flop_columns(v.pass_flops, median(variant)).c_str());
  }
  const MatmulPrecision first = precisions.front();
  const GemmBackend last_backend = backends.back();
  const bool last_width = widths.back();
  if (modes.size() == 2) {
    std::printf("(%s) / (%s) time: %.3f\n", mode_names[modes[1]], mode_names[modes[0]],
                median({modes[1], first, last_backend, last_width}) /
                    median({modes[0], first, last_backend, last_width}));
  }
  if (precisions.size() == 2) {
    std::printf("bf16 / fp32 time: %.3f\n",
                median({modes.back(), MatmulPrecision::kBFloat16, last_backend, last_width}) /
                    median({modes.back(), MatmulPrecision::kFloat32, last_backend, last_width}));
  }
  if (backends.size() == 2) {
    std::printf("onednn / blas time: %.3f\n", median({modes.back(), first, GemmBackend::kOneDnn, last_width}) /
                                                 median({modes.back(), first, GemmBackend::kBlas, last_width}));
  }
  if (widths.size() == 2) {
    std::printf("AVX-512 / AVX2 attention time: %.3f\n", median({modes.back(), first, last_backend, true}) /
                                                            median({modes.back(), first, last_backend, false}));
  }
  set_mode(modes.back());
  SetGemmBackend(last_backend);
  SetSmallHeadAttentionAvx512(last_width);

  // One more full pass of the last variant under LibTorch's profiler: every
  // operator and autograd node with its thread and time span, as a Chrome
  // trace (read by tests/bench/trace_summary.py).
  if (!args["trace"].empty()) {
    namespace prof = torch::autograd::profiler;
    const torch::profiler::impl::ProfilerConfig config(torch::profiler::impl::ProfilerState::KINETO,
                                                       /*report_input_shapes=*/true, /*profile_memory=*/true);
    const std::set<torch::profiler::impl::ActivityType> cpu = {torch::profiler::impl::ActivityType::CPU};
    prof::prepareProfiler(config, cpu);
    prof::enableProfiler(config, cpu);
    full_pass();
    prof::disableProfiler()->save(args["trace"]);
    std::printf("trace of one full pass: %s\n", args["trace"].c_str());
  }

  // Blocks, each timed alone with the shapes of the full pass (no grad).
  if (!backward && args["blocks"] != "0" && !on_cuda) {
    torch::NoGradGuard no_grad;
    net->eval();
    auto time_block = [&](const char* name, const std::function<void()>& fn) {
      double flops = 0;
      int64_t live = 0;
      {
        FlopCounter counter;
        LiveMemoryTracker memory;
        fn();
        flops = counter.flops();
        live = memory.peak_bytes();
      }
      std::vector<double> ts;
      for (int r = 0; r < reps; ++r) ts.push_back(Seconds(fn));
      std::sort(ts.begin(), ts.end());
      std::printf("  %-54s %8.3f s %s %7.0f MB live\n", name, ts[ts.size() / 2],
                  flop_columns(flops, ts[ts.size() / 2]).c_str(), live / 1048576.0);
    };
    FeatureNet fpn(FeatureNetOptions(options.fpn_base_channels));
    fpn->eval();
    const torch::Tensor flat = images.view({V, 3, H, W});
    time_block("FPN (all views)", [&] { fpn->forward(flat); });
    const int64_t C1 = options.StageChannels(0);
    const torch::Tensor f1 = torch::randn({1, V, C1, H / 4, W / 4});
    const torch::Tensor projs1 = ProjectionMatrix(ScaleIntrinsics(K.view({V, 3, 3}), 0.25), E.view({V, 4, 4})).view({1, V, 4, 4});
    if (options.use_wet) {
      Wet wet(WetOptions(C1, options.wet_num_heads, options.wet_window)
                  .num_blocks(options.wet_num_blocks)
                  .mlp_ratio(options.wet_mlp_ratio)
                  .chunk(options.attention_chunk));
      wet->eval();
      for (const MatmulPrecision precision : precisions) {
        SetMatmulPrecision(precision);
        time_block((std::string("WET (intra + epipolar inter), ") + MatmulPrecisionName(precision)).c_str(),
                   [&] { wet->forward(f1, projs1, torch::full({1, H / 4, W / 4}, 5.f)); });
      }
    }
    const double scales[3] = {0.25, 0.5, 1.0};
    for (int s = 0; s < 3; ++s) {
      const int64_t h = H * scales[s], w = W * scales[s], C = options.StageChannels(s), D = options.num_depths[s];
      const torch::Tensor projs =
          ProjectionMatrix(ScaleIntrinsics(K.view({V, 3, 3}), scales[s]), E.view({V, 4, 4})).view({1, V, 4, 4});
      std::vector<torch::Tensor> feats;
      std::vector<torch::Tensor> src_projs;
      std::vector<torch::Tensor> greys;
      for (int64_t v = 0; v < V; ++v) feats.push_back(torch::randn({1, C, h, w}));
      for (int64_t v = 0; options.ncc_window > 0 && v < V; ++v) greys.push_back(torch::rand({1, 1, h, w}));
      for (int64_t v = 1; v < V; ++v) src_projs.push_back(projs.select(1, v));
      const torch::Tensor hyp = InitialHypotheses(dmin, dmax, D, h, w, DepthSampling::kLinear);
      CostVolume cv(CostVolumeOptions(options.num_groups).ncc_window(options.ncc_window));
      cv->eval();
      // Stage 1 computes the per-view weights (PixelwiseNet); later stages
      // reuse them upsampled, as the network does.
      std::vector<torch::Tensor> weights, given;
      for (int64_t v = 1; v < V; ++v) given.push_back(torch::rand({1, 1, h, w}));
      for (int mode : modes) {
        set_mode(mode);
        const std::string one = "stage " + std::to_string(s + 1) + " warp + gwc of one source" +
                                (mode == 3 ? " (fused, portable)" : mode ? " (fused)" : "");
        time_block(one.c_str(), [&] {
          WarpedGroupCorrelation(feats[0], feats[1], src_projs[0], projs.select(1, 0), hyp, options.num_groups);
        });
        const std::string name = "stage " + std::to_string(s + 1) + " cost volume (" +
                                 (mode == 3 ? "fused + sums, portable " : mode == 2 ? "fused + sums " : mode == 1 ? "fused " : "") +
                                 "warp + gwc" + (options.ncc_window > 0 ? " + ncc" : "") +
                                 (s == 0 ? " + view weights)" : ")");
        time_block(name.c_str(), [&] {
          weights = s == 0 ? std::vector<torch::Tensor>() : given;
          cv->forward(feats[0], std::vector<torch::Tensor>(feats.begin() + 1, feats.end()), projs.select(1, 0),
                      src_projs, hyp, &weights, greys.empty() ? torch::Tensor() : greys[0],
                      greys.empty() ? greys : std::vector<torch::Tensor>(greys.begin() + 1, greys.end()));
        });
      }
      set_mode(modes.back());
      const int64_t extra = cv->OutputChannels() - options.num_groups;
      const torch::Tensor volume = torch::randn({1, options.num_groups + extra, D, h, w});
      const std::string rname = "stage " + std::to_string(s + 1) + " regularizer";
      if (options.regularizer == Regularizer::kCostTransformer) {
        CostTransformer ct(CostTransformerOptions(options.num_groups, options.ct_embed_dim)
                               .extra_channels(extra)
                               .window({options.ct_window[0], options.ct_window[1], options.ct_window[2]})
                               .num_blocks(options.ct_num_blocks)
                               .num_heads(options.ct_num_heads)
                               .mlp_ratio(options.ct_mlp_ratio)
                               .chunk(options.attention_chunk));
        ct->eval();
        for (const MatmulPrecision precision : precisions) {
          SetMatmulPrecision(precision);
          time_block((rname + ", " + MatmulPrecisionName(precision)).c_str(), [&] { ct->forward(volume); });
        }
      } else {
        CostRegNet reg(CostRegNetOptions(options.num_groups + extra, options.cnn3d_base_channels));
        reg->eval();
        time_block(rname.c_str(), [&] { reg->forward(volume); });
      }
    }
  }
  return 0;
}
