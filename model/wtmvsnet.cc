#include "model/wtmvsnet.h"

#include <stdexcept>

#include <ATen/record_function.h>

#include "model/functional/channels_last_conv.h"
#include "model/functional/views.h"
#include "model/functional/warping.h"
#include "model/patch_ncc.h"

namespace wtmvs::model {

namespace F = torch::nn::functional;

torch::Tensor InitialHypotheses(const torch::Tensor& depth_min, const torch::Tensor& depth_max, int64_t num,
                                int64_t height, int64_t width, DepthSampling sampling) {
  const int64_t B = depth_min.size(0);
  const torch::Tensor t = torch::linspace(0, 1, num, depth_min.options()).view({1, num});  // [1, D]
  const torch::Tensor lo = depth_min.view({B, 1}), hi = depth_max.view({B, 1});
  const torch::Tensor d = sampling == DepthSampling::kLinear ? lo + (hi - lo) * t
                                                             : 1.0 / (1.0 / lo + (1.0 / hi - 1.0 / lo) * t);
  return d.view({B, num, 1, 1}).expand({B, num, height, width}).contiguous();
}

torch::Tensor RefinedHypotheses(const torch::Tensor& depth, const torch::Tensor& depth_min,
                                const torch::Tensor& depth_max, int64_t num, const torch::Tensor& interval) {
  const int64_t B = depth.size(0);
  const torch::Tensor step = interval.view({B, 1, 1});
  const torch::Tensor span = step * (num - 1);
  const torch::Tensor lo = depth_min.view({B, 1, 1}), hi = depth_max.view({B, 1, 1});
  // Lowest hypothesis: centred on the depth, then moved inside the range.
  const torch::Tensor start = torch::max(torch::min(depth - span / 2, hi - span), lo);  // [B, H, W]
  const torch::Tensor k = torch::arange(num, depth.options()).view({1, num, 1, 1});
  return start.unsqueeze(1) + k * step.unsqueeze(1);  // [B, D, H, W]
}

DepthReadout ReadDepth(const torch::Tensor& prob, const torch::Tensor& hypotheses) {
  DepthReadout r;
  const auto [max_prob, index] = prob.max(1);  // [B, H, W]
  r.depth = hypotheses.gather(1, index.unsqueeze(1)).squeeze(1);
  r.expected_depth = (prob * hypotheses).sum(1);
  r.confidence = max_prob;
  const int64_t D = prob.size(1);
  // Mass of hypotheses index-1 .. index+2 (CasMVSNet's photometric confidence).
  const torch::Tensor padded = F::pad(prob.unsqueeze(1), F::PadFuncOptions({0, 0, 0, 0, 1, 2})).squeeze(1);
  const torch::Tensor sum4 = padded.slice(1, 0, D) + padded.slice(1, 1, D + 1) + padded.slice(1, 2, D + 2) +
                             padded.slice(1, 3, D + 3);
  r.confidence_sum4 = sum4.gather(1, index.unsqueeze(1)).squeeze(1);
  return r;
}

void CheckConfidenceRule(const std::string& rule) {
  if (rule != "final" && rule != "sum4" && rule != "stages") {
    throw std::invalid_argument("confidence rule (--WTMVS.confidence) must be final, sum4 or stages, got '" + rule +
                                "'");
  }
}

torch::Tensor ConfidenceMap(const WtMvsNetOutput& out, const std::string& rule) {
  CheckConfidenceRule(rule);
  const int64_t H = out.depth.size(1), W = out.depth.size(2);
  auto at_output_size = [&](const torch::Tensor& c) {  // [B, h, w] of the padded grid -> [B, H, W]
    const int64_t Hp = out.stages.back().readout.depth.size(1), Wp = out.stages.back().readout.depth.size(2);
    const torch::Tensor up =
        c.size(1) == Hp ? c
                        : F::interpolate(c.unsqueeze(1), F::InterpolateFuncOptions()
                                                             .size(std::vector<int64_t>{Hp, Wp})
                                                             .mode(torch::kNearest))
                              .squeeze(1);
    return Crop(up, 1, {H, W});
  };
  if (rule == "final") return out.confidence;
  if (rule == "sum4") return at_output_size(out.stages.back().readout.confidence_sum4);
  torch::Tensor c = at_output_size(out.stages[0].readout.confidence_sum4);  // "stages"
  for (size_t s = 1; s < out.stages.size(); ++s) c = c * at_output_size(out.stages[s].readout.confidence_sum4);
  return c;
}

WtMvsNetImpl::WtMvsNetImpl(const WtMvsNetOptions& options_) : options(options_) { reset(); }

void WtMvsNetImpl::reset() {
  options.Check();
  const int64_t b = options.fpn_base_channels;
  feature = register_module("feature", FeatureNet(FeatureNetOptions(b)));
  if (options.use_wet) {
    wet = register_module("wet", Wet(WetOptions(4 * b, options.wet_num_heads, options.wet_window)
                                         .num_blocks(options.wet_num_blocks)
                                         .mlp_ratio(options.wet_mlp_ratio)
                                         .chunk(options.attention_chunk)));
    if (options.wet_pathway) {
      auto conv = [](int64_t in, int64_t out, int64_t k) {
        return torch::nn::Conv2d(torch::nn::Conv2dOptions(in, out, k).padding(k / 2).bias(false));
      };
      reduce1 = register_module("reduce1", conv(4 * b, 2 * b, 1));
      smooth1 = register_module("smooth1", conv(2 * b, 2 * b, 3));
      reduce2 = register_module("reduce2", conv(2 * b, b, 1));
      smooth2 = register_module("smooth2", conv(b, b, 3));
    }
  }
  cost_volume = register_module("cost_volume", CostVolume(CostVolumeOptions(options.num_groups)
                                                              .use_view_weights(options.use_view_weights)
                                                              .ncc_window(options.ncc_window)));
  const int64_t extra = cost_volume->OutputChannels() - options.num_groups;  // the NCC channel
  regularizers = register_module("regularizers", torch::nn::ModuleList());
  for (int s = 0; s < options.NumStages(); ++s) {
    if (options.regularizer == Regularizer::kCostTransformer) {
      const Window3 window{options.ct_window[0], options.ct_window[1], options.ct_window[2]};
      regularizers->push_back(CostTransformer(CostTransformerOptions(options.num_groups, options.ct_embed_dim)
                                                  .extra_channels(extra)
                                                  .window(window)
                                                  .num_blocks(options.ct_num_blocks)
                                                  .num_heads(options.ct_num_heads)
                                                  .mlp_ratio(options.ct_mlp_ratio)
                                                  .chunk(options.attention_chunk)));
    } else {
      regularizers->push_back(
          CostRegNet(CostRegNetOptions(options.num_groups + extra, options.cnn3d_base_channels)));
    }
  }
}

torch::Tensor WtMvsNetImpl::Regularize(int stage, const torch::Tensor& volume) {
  if (options.regularizer == Regularizer::kCostTransformer) {
    return regularizers[stage]->as<CostTransformer>()->forward(volume);
  }
  return regularizers[stage]->as<CostRegNet>()->forward(volume);
}

StageOutput WtMvsNetImpl::RunStage(int stage, const std::vector<torch::Tensor>& features,
                                   const torch::Tensor& projs, const torch::Tensor& hypotheses,
                                   std::vector<torch::Tensor>* view_weights, const std::vector<torch::Tensor>& greys) {
  // features: V x [B, C, h, w]; projs: [B, V, 4, 4] at this stage's scale;
  // greys: V x [B, 1, h, w] with the NCC channel, else empty.
  std::vector<torch::Tensor> srcs(features.begin() + 1, features.end());
  std::vector<torch::Tensor> src_projs;
  for (size_t v = 1; v < features.size(); ++v) src_projs.push_back(projs.select(1, static_cast<int64_t>(v)));
  const torch::Tensor ref_grey = greys.empty() ? torch::Tensor() : greys[0];
  const std::vector<torch::Tensor> src_greys = greys.empty() ? greys : std::vector<torch::Tensor>(greys.begin() + 1, greys.end());
  // Block scopes name each step for LibTorch's profiler (the bench's --trace).
  torch::Tensor volume;
  {
    RECORD_USER_SCOPE("wtmvs::cost_volume");
    volume = cost_volume(features[0], srcs, projs.select(1, 0), src_projs, hypotheses, view_weights, ref_grey,
                         src_greys);  // [B, G (+1), D, h, w]
  }
  StageOutput out;
  out.hypotheses = hypotheses;
  {
    RECORD_USER_SCOPE("wtmvs::regularizer");
    out.prob = torch::softmax(Regularize(stage, volume), 1);  // [B, D, h, w]
  }
  RECORD_USER_SCOPE("wtmvs::readout");
  out.readout = ReadDepth(out.prob, hypotheses);
  return out;
}

void CheckDepthReadout(const std::string& rule) {
  if (rule != "wta" && rule != "local" && rule != "expectation") {
    throw std::invalid_argument("depth read-out (--WTMVS.depth_readout) must be wta, local or expectation, got '" +
                                rule + "'");
  }
}

torch::Tensor DepthMap(const WtMvsNetOutput& out, const std::string& rule) {
  CheckDepthReadout(rule);
  if (rule == "wta") return out.depth;
  const int64_t H = out.depth.size(1), W = out.depth.size(2);
  const StageOutput& last = out.stages.back();
  torch::Tensor depth;
  if (rule == "expectation") {
    depth = last.readout.expected_depth;
  } else {  // local: winner and its two neighbours; [B, 1, h, w] indices clamped to the volume
    const int64_t D = last.prob.size(1);
    const torch::Tensor index = last.prob.argmax(1, /*keepdim=*/true);
    torch::Tensor mass = torch::zeros_like(last.readout.depth).unsqueeze(1);
    torch::Tensor sum = torch::zeros_like(mass);
    for (int64_t offset = -1; offset <= 1; ++offset) {
      const torch::Tensor k = (index + offset).clamp(0, D - 1);
      // A neighbour outside the volume counts as the winner again with no weight.
      const torch::Tensor inside = ((index + offset) == k).to(last.prob.scalar_type());
      const torch::Tensor p = last.prob.gather(1, k) * inside;
      mass = mass + p;
      sum = sum + p * last.hypotheses.gather(1, k);
    }
    depth = (sum / mass.clamp_min(1e-12)).squeeze(1);
  }
  return Crop(depth, 1, {H, W});
}

WtMvsNetOutput WtMvsNetImpl::forward(const torch::Tensor& images, const torch::Tensor& K, const torch::Tensor& E,
                                     const torch::Tensor& depth_min, const torch::Tensor& depth_max) {
  return forward(images, K, E, depth_min, depth_max, nullptr);
}

namespace {

// The FPN's 3 x [V, C_s, h_s, w_s] from per-view features, the missing ones
// computed from `padded` ([V, 3, Hp, Wp]) and filled in.
std::vector<torch::Tensor> BatchViewFeatures(FeatureNet& feature, const torch::Tensor& padded,
                                             std::vector<ViewFeatures>* features) {
  std::vector<std::vector<torch::Tensor>> per_scale(3);
  for (int64_t v = 0; v < padded.size(0); ++v) {
    ViewFeatures& f = (*features)[v];
    if (f.empty()) f = feature(padded.slice(0, v, v + 1));
    for (int s = 0; s < 3; ++s) per_scale[s].push_back(f[s]);
  }
  std::vector<torch::Tensor> fpn;
  for (const auto& views : per_scale) fpn.push_back(torch::cat(views, 0));
  return fpn;
}

}  // namespace

WtMvsNetOutput WtMvsNetImpl::forward(const torch::Tensor& images, const torch::Tensor& K, const torch::Tensor& E,
                                     const torch::Tensor& depth_min, const torch::Tensor& depth_max,
                                     std::vector<ViewFeatures>* features) {
  TORCH_CHECK(images.dim() == 5 && images.size(2) == 3, "WtMvsNet expects images [B, V, 3, H, W], got ",
              images.sizes());
  const int64_t B = images.size(0), V = images.size(1), H = images.size(3), W = images.size(4);
  TORCH_CHECK(V >= 2, "WtMvsNet needs a reference and at least one source view");
  TORCH_CHECK(K.sizes() == torch::IntArrayRef({B, V, 3, 3}) && E.sizes() == torch::IntArrayRef({B, V, 4, 4}),
              "WtMvsNet: K must be [B, V, 3, 3] and E [B, V, 4, 4]");
  // Pad bottom/right to multiples of 4: the origin and K are unchanged.
  const int64_t ph = (4 - H % 4) % 4, pw = (4 - W % 4) % 4;
  const torch::Tensor flat = images.reshape({B * V, 3, H, W});
  const torch::Tensor padded =
      ph + pw == 0 ? flat : F::pad(flat, F::PadFuncOptions({0, pw, 0, ph}).mode(torch::kReplicate));
  const int64_t Hp = H + ph, Wp = W + pw;

  // FPN on every view: 3 x [B*V, C_s, h_s, w_s].
  if (features != nullptr) {
    TORCH_CHECK(!torch::GradMode::is_enabled() && B == 1 && static_cast<int64_t>(features->size()) == V,
                "WtMvsNet: per-view features are for inference on one reference, one entry a view");
  }
  std::vector<torch::Tensor> fpn;
  {
    RECORD_USER_SCOPE("wtmvs::fpn");
    fpn = features == nullptr ? feature(padded) : BatchViewFeatures(feature, padded, features);
  }
  const double scales[3] = {0.25, 0.5, 1.0};
  std::vector<torch::Tensor> projs;  // per stage [B, V, 4, 4]
  for (int s = 0; s < 3; ++s) {
    projs.push_back(ProjectionMatrix(ScaleIntrinsics(K.reshape({B * V, 3, 3}), scales[s]), E.reshape({B * V, 4, 4}))
                        .view({B, V, 4, 4}));
  }
  auto per_view = [&](const torch::Tensor& f) { return SplitViews(f, V); };
  // Grey images per stage for the NCC channel: 3 x V x [B, 1, h_s, w_s].
  std::vector<std::vector<torch::Tensor>> greys(3);
  if (options.ncc_window > 0) {
    const int64_t factors[3] = {4, 2, 1};
    for (int s = 0; s < 3; ++s) greys[s] = per_view(GreyAtScale(padded, factors[s]));
  }

  WtMvsNetOutput out;
  const torch::Tensor base_interval = (depth_max - depth_min) / options.num_base_planes;  // [B]
  const torch::Tensor hyp1 =
      InitialHypotheses(depth_min, depth_max, options.num_depths[0], Hp / 4, Wp / 4, options.stage1_sampling);
  if (options.use_wet) {
    // Pass A: stage 1 without WET; its depth places the epipolar windows.
    // Its output is detached, so it runs without autograd: no graph, no
    // saved activations (batch norm still normalises by, and updates, the
    // batch statistics in training mode).
    {
      RECORD_USER_SCOPE("wtmvs::pass_a");
      torch::NoGradGuard no_grad;
      std::vector<torch::Tensor> weights_a;  // its own view weights, not used after
      out.pass_a_depth = RunStage(0, per_view(fpn[0]), projs[0], hyp1, &weights_a, greys[0]).readout.depth;
    }
    RECORD_USER_SCOPE("wtmvs::wet");
    const int64_t C = fpn[0].size(1);
    fpn[0] = wet(fpn[0].view({B, V, C, Hp / 4, Wp / 4}), projs[0], out.pass_a_depth)
                 .reshape({B * V, C, Hp / 4, Wp / 4});
    if (options.wet_pathway) {
      auto up = [](const torch::Tensor& x) {
        return F::interpolate(x, F::InterpolateFuncOptions().scale_factor(std::vector<double>{2, 2}).mode(torch::kNearest));
      };
      // In training channels-last, as the FPN's outputs (fpn.h): the
      // convolutions' weight gradients by the project's kernel, no layout
      // copies on the way to the warp kernels.
      const torch::Tensor wet_out = torch::GradMode::is_enabled()
                                        ? fpn[0].contiguous(torch::MemoryFormat::ChannelsLast)
                                        : fpn[0];
      fpn[1] = ChannelsLastConv2d(up(ChannelsLastConv2d(wet_out, *reduce1)) + fpn[1], *smooth1);
      fpn[2] = ChannelsLastConv2d(up(ChannelsLastConv2d(fpn[1], *reduce2)) + fpn[2], *smooth2);
    }
  }

  std::vector<torch::Tensor> view_weights;
  torch::Tensor hypotheses = hyp1;
  for (int s = 0; s < options.NumStages(); ++s) {
    const int64_t h = Hp * scales[s], w = Wp * scales[s];
    if (s > 0) {
      const torch::Tensor prev = out.stages.back().readout.depth.detach().unsqueeze(1);
      const torch::Tensor depth_up =
          F::interpolate(prev, F::InterpolateFuncOptions().size(std::vector<int64_t>{h, w}).mode(torch::kBilinear).align_corners(false))
              .squeeze(1);
      hypotheses = RefinedHypotheses(depth_up, depth_min, depth_max, options.num_depths[s],
                                     base_interval * options.interval_ratios[s]);
      for (auto& weight : view_weights) {
        weight = F::interpolate(weight, F::InterpolateFuncOptions().size(std::vector<int64_t>{h, w}).mode(torch::kNearest));
      }
    }
    RECORD_USER_SCOPE(s == 0 ? "wtmvs::stage1" : s == 1 ? "wtmvs::stage2" : "wtmvs::stage3");
    out.stages.push_back(RunStage(s, per_view(fpn[s]), projs[s], hypotheses, &view_weights, greys[s]));
  }
  out.depth = out.stages.back().readout.depth.slice(1, 0, H).slice(2, 0, W);
  out.confidence = out.stages.back().readout.confidence.slice(1, 0, H).slice(2, 0, W);
  return out;
}

}  // namespace wtmvs::model
