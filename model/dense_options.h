// Options of the dense stage (`colmap-wtmvs dense`), without LibTorch.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "colmap_bridge/view_selection.h"
#include "model/adapt/adapt_options.h"
#include "model/refine/refine_options.h"
#include "fusion/builtin_fusion.h"
#include "fusion/consistency_filter.h"
#include "fusion/occlusion_fill.h"
#include "fusion/stereo_fusion_runner.h"

namespace wtmvs::model {

struct DenseOptions {
  std::string workspace_path;
  // Network weights (our checkpoint format); empty: the shipped default
  // (model/default_weights.h).
  std::string checkpoint;
  bridge::ViewSelectionOptions views;
  bridge::DepthRangeOptions depth_range;
  // Take problems from stereo/patch-match.cfg when it exists.
  bool use_patch_match_cfg = true;
  // Longest network input side (maps are written at the network size; K is
  // scaled per axis exactly as stereo_fusion does).
  int max_image_size = 1152;
  // FPN features of the images already through the network are kept for the
  // references they serve next, up to this many MB (least recently used
  // first out; model/feature_cache.h): 17 MB an image at 640x480, 56 at
  // 864x1152. 0: every reference computes its views' features.
  int feature_cache_mb = 512;
  // "auto": a reference whose sources lie clearly above or below it (epipolar
  // lines close to vertical, e.g. a camera rolled 90 deg; the rule is
  // bridge::BaselinesMostlyVertical) goes through the network turned a
  // quarter, its maps turned back; "none": every image as it is.
  std::string orientation = "auto";
  // Photometric maps: pixels whose confidence is below this are 0.
  double min_confidence = 0.1;
  // Which confidence (model/wtmvsnet.h ConfidenceMap): final, sum4 or stages
  // (chosen by measurement, docs/benchmarks.md "Confidence rules").
  std::string confidence = "stages";
  // Which depth (model/wtmvsnet.h DepthMap): local (chosen by measurement,
  // docs/model-card.md "Depth read-out"), expectation or wta (the paper's
  // winner-take-all).
  std::string depth_readout = "local";
  fusion::ConsistencyFilterOptions geometric;
  // After the geometric filter, the pixels it leaves without depth that no
  // source can see take their epipolar lines' background depth
  // (fusion/occlusion_fill.h): "auto" for references with a single source
  // (a stereo pair: the filter is then a left-right check, whose holes
  // stereo matchers fill), "1" for all, "0" for none. Chosen by measurement
  // (docs/model-card.md "Occlusion fill").
  std::string occlusion_fill = "auto";
  fusion::OcclusionFillOptions occlusion_fill_options;
  // Whether a reference with this many sources (its problem's, whether or
  // not their maps exist yet) gets the occlusion fill.
  bool FillsOcclusions(size_t num_sources) const;
  // Per-scene self-supervised adaptation before the photometric pass (off by
  // default); the adapted weights are kept in stereo/wtmvs_adapted.ckpt and
  // reused by later runs (shards, resume) unless `overwrite` or they were
  // adapted from another checkpoint, options or views (the .key beside them).
  AdaptOptions adapt;
  // Photometric refinement of each photometric map against its sources after
  // the network (model/refine/patch_match_refinement.h; 4 sweeps by default).
  RefineOptions refine;
  // Redo images whose outputs exist.
  bool overwrite = false;
  // Only these reference images (empty: all), and the shard_index-th of
  // num_shards interleaved parts of them.
  std::vector<std::string> image_names;
  int shard_index = 0;
  int num_shards = 1;
  // After the maps, into WORKSPACE/fused.ply (+ .vis): "colmap" (run `colmap
  // stereo_fusion`), "builtin" (fusion/builtin_fusion.h), "none", or "auto"
  // (colmap when the binary is found, else builtin).
  std::string fusion = "auto";
  fusion::StereoFusionRunnerOptions stereo_fusion;
  fusion::BuiltinFusionOptions builtin_fusion;
  // Then `colmap poisson_mesher` into WORKSPACE/meshed-poisson.ply.
  bool poisson_mesh = false;
  std::vector<std::pair<std::string, std::string>> poisson_options;  // --PoissonMeshing.NAME VALUE
  // Colour-mapped PNGs of every computed depth and confidence map in
  // WORKSPACE/stereo/previews/NAME.{depth,confidence}.png.
  bool write_previews = false;
  // "cpu", "cuda", "cuda:N" and intra-op threads (<= 0: all).
  std::string device = "cpu";
  int num_threads = -1;
  // Transformer matmuls: auto, fp32 or bf16 (model::RuntimeOptions::precision).
  std::string precision = "fp32";
  // Float32 products: auto, blas or onednn (model::RuntimeOptions::gemm_backend).
  std::string gemm_backend = "auto";

  void Check() const;  // throws std::invalid_argument
};

}  // namespace wtmvs::model
