#include <map>
#include <sstream>

#include "colmap_bridge/errors.h"
#include "colmap_bridge/file_utils.h"
#include "model/dense_controller.h"
#include "plugin/command_util.h"
#include "plugin/dense_option_args.h"
#include "plugin/commands.h"
#include "plugin/fusion_options.h"
#include "plugin/option_manager.h"
#include "plugin/view_options.h"

namespace wtmvs::plugin {

void AddDenseOptions(OptionManager* manager_ptr, DenseOptionArgs* args) {
  OptionManager& manager = *manager_ptr;
  model::DenseOptions& options = args->options;
  ViewOptionArgs& view_args = args->views;
  std::string& image_names = args->image_names;
  FusionOptionArgs& fusion_args = args->fusion;
  manager.AddDefaultOption("WTMVS.checkpoint", &options.checkpoint, "Network weights (colmap-wtmvs checkpoint); empty: the shipped "
                           "default, share/colmap-wtmvs/wtmvsnet_synth.ckpt.");
  AddViewOptions(&manager, &view_args);
  manager.AddDefaultOption("WTMVS.max_image_size", &options.max_image_size, "Longest network input side.");
  manager.AddDefaultOption("WTMVS.feature_cache_mb", &options.feature_cache_mb,
                           "MB of FPN features kept for the references an image serves next (0: none).");
  manager.AddDefaultOption("WTMVS.orientation", &options.orientation,
                           "auto (a reference whose sources lie above or below it goes through the network "
                           "turned 90 deg, its maps turned back) or none.");
  manager.AddDefaultOption("WTMVS.min_confidence", &options.min_confidence,
                           "Photometric maps: confidence below which depth is 0.");
  manager.AddDefaultOption("WTMVS.confidence", &options.confidence,
                           "Confidence map: final (final stage's max probability), sum4 (its mass around the "
                           "winner) or stages (product of every stage's sum4).");
  manager.AddDefaultOption("WTMVS.depth_readout", &options.depth_readout,
                           "Depth from the final stage: local (probability-weighted mean of the winner and its "
                           "two neighbouring hypotheses), expectation (over all of them) or wta (winner-take-"
                           "all, the paper).");
  manager.AddDefaultOption("WTMVS.filter_max_reproj_error", &options.geometric.max_reproj_error,
                           "Geometric filter: reprojection error (pixels).");
  manager.AddDefaultOption("WTMVS.filter_max_relative_depth_error", &options.geometric.max_relative_depth_error,
                           "Geometric filter: relative depth error.");
  manager.AddDefaultOption("WTMVS.filter_min_num_consistent", &options.geometric.min_num_consistent,
                           "Geometric filter: agreeing views (clamped to the sources available).");
  manager.AddDefaultOption("WTMVS.filter_min_triangulation_angle",
                           &options.geometric.min_triangulation_angle_deg,
                           "Geometric filter: a source agrees only where its ray and the reference's meet at "
                           "this angle or more (degrees; COLMAP's PatchMatchStereo.filter_min_triangulation_angle); "
                           "0: any angle.");
  manager.AddDefaultOption("WTMVS.occlusion_fill", &options.occlusion_fill,
                           "After the geometric filter, pixels it left without depth that no source can see "
                           "(occluded or outside their images) take the background depth of their epipolar line "
                           "(fusion/occlusion_fill.h): auto (references with one source: stereo pairs), 1 (all) or 0.");
  manager.AddDefaultOption("WTMVS.occlusion_fill_max_gap", &options.occlusion_fill_options.max_gap,
                           "Occlusion fill: how far along the epipolar line to look for kept pixels (share of the "
                           "map's larger side).");
  manager.AddDefaultOption("WTMVS.occlusion_fill_min_run", &options.occlusion_fill_options.min_run,
                           "Occlusion fill: a kept pixel anchors the fill only where it begins a run of this many kept "
                           "pixels along the line.");
  manager.AddDefaultOption("WTMVS.occlusion_fill_max_relative_depth_error",
                           &options.occlusion_fill_options.max_relative_depth_error,
                           "Occlusion fill: a source whose depth lies more than this share beyond the filled point "
                           "rules it out.");
  manager.AddDefaultOption("WTMVS.adapt_steps", &options.adapt.num_steps,
                           "Per-scene self-supervised adaptation: Adam steps on the workspace's own images "
                           "(photometric loss, docs/model.md) before the maps; 0: off.");
  manager.AddDefaultOption("WTMVS.adapt_learning_rate", &options.adapt.learning_rate, "Adaptation: Adam learning rate.");
  manager.AddDefaultOption("WTMVS.adapt_num_views", &options.adapt.num_views,
                           "Adaptation: views per step (the reference and its best sources).");
  manager.AddDefaultOption("WTMVS.adapt_crop_width", &options.adapt.crop_width, "Adaptation: crop width (multiple of 32).");
  manager.AddDefaultOption("WTMVS.adapt_crop_height", &options.adapt.crop_height,
                           "Adaptation: crop height (multiple of 32).");
  manager.AddDefaultOption("WTMVS.adapt_smoothness_weight", &options.adapt.smoothness_weight,
                           "Adaptation: weight of the edge-aware depth smoothness.");
  manager.AddDefaultOption("WTMVS.adapt_photometric_weight", &options.adapt.photometric_weight,
                           "Adaptation: weight of the photometric loss (0: pseudo-labels alone).");
  manager.AddDefaultOption("WTMVS.adapt_pseudo_label_rounds", &options.adapt.pseudo_label_rounds,
                           "Adaptation: self-training rounds, each labelling every reference with the depth the "
                           "geometric filter keeps, then adapt_steps steps on those labels (0: off).");
  manager.AddDefaultOption("WTMVS.adapt_pseudo_label_weight", &options.adapt.pseudo_label_weight,
                           "Adaptation: weight of the cross-entropy on the pseudo-labels.");
  manager.AddDefaultOption("WTMVS.refine_iterations", &options.refine.num_iterations,
                           "Photometric refinement after the network: red-black PatchMatch sweeps (plane "
                           "propagation, perturbation) on the NCC against the sources, from the network's "
                           "depth; 0: off (docs/model.md).");
  manager.AddDefaultOption("WTMVS.refine_init", &options.refine.init,
                           "Refinement: starting planes, network (its depth) or random (PatchMatch alone, an "
                           "ablation).");
  manager.AddDefaultOption("WTMVS.refine_window_radius", &options.refine.window_radius,
                           "Refinement: NCC window radius (pixels; the window is 2 r + 1 wide).");
  manager.AddDefaultOption("WTMVS.refine_window_step", &options.refine.window_step,
                           "Refinement: NCC taps every this many pixels of the window (2: a quarter of them).");
  manager.AddDefaultOption("WTMVS.refine_num_best_sources", &options.refine.num_best_sources,
                           "Refinement: a plane's cost is the mean of this many best sources' 1 - NCC.");
  manager.AddDefaultOption("WTMVS.refine_max_sources", &options.refine.max_sources,
                           "Refinement: match against the first this many sources (view selection's ranking); the "
                           "network sees all WTMVS.num_src_images (0: all).");
  manager.AddDefaultOption("WTMVS.refine_pixel_sources", &options.refine.pixel_sources,
                           "Refinement: score each pixel's planes in only the this many sources that match its "
                           "starting plane best (0: all).");
  manager.AddDefaultOption("WTMVS.refine_max_cost", &options.refine.max_cost,
                           "Refinement: pixels matched at most this cost (1 - NCC) take the refined depth; "
                           "the others keep the network's.");
  manager.AddDefaultOption("WTMVS.refine_depth_perturbation", &options.refine.depth_perturbation,
                           "Refinement: first sweep's random depth change (share of the depth; halved each sweep).");
  manager.AddDefaultOption("WTMVS.refine_normal_perturbation_deg", &options.refine.normal_perturbation_deg,
                           "Refinement: first sweep's random normal change (degrees; halved each sweep).");
  manager.AddDefaultOption("WTMVS.refine_trust_confidence", &options.refine.trust_confidence,
                           "Refinement: where the network's confidence is at least this, the depth stays within "
                           "refine_trust_band of the network's (> 1: nowhere).");
  manager.AddDefaultOption("WTMVS.refine_trust_band", &options.refine.trust_band,
                           "Refinement: the band around a trusted network depth (share of the depth).");
  manager.AddDefaultOption("WTMVS.refine_geometric_iterations", &options.refine.geometric_iterations,
                           "Geometric pass (COLMAP's geom_consistency): sweeps refining each photometric map "
                           "against its sources' images and photometric depth maps before the geometric filter "
                           "(0: off).");
  manager.AddDefaultOption("WTMVS.refine_geometric_weight", &options.refine.geometric_weight,
                           "Geometric pass: cost per pixel of forward-backward reprojection error, added to 1 - NCC.");
  manager.AddDefaultOption("WTMVS.refine_geometric_max_sources", &options.refine.geometric_max_sources,
                           "Geometric pass: match against the first this many sources (0: all).");
  manager.AddDefaultOption("WTMVS.refine_geometric_max_error", &options.refine.geometric_max_error,
                           "Geometric pass: the reprojection error's cap (pixels).");
  manager.AddDefaultOption("WTMVS.refine_bound_geometric_costs", &options.refine.bound_geometric_costs,
                           "Geometric pass: score a source's window only where its reprojection term leaves it a "
                           "chance to count (the same maps bit for bit; 0: every window, for timing).");
  manager.AddDefaultOption("WTMVS.refine_min_texture_stddev", &options.refine.min_texture_stddev,
                           "Refinement: windows with a grey standard deviation below this (images in [0, 1]) "
                           "are not matched.");
  manager.AddDefaultOption("WTMVS.refine_bilateral_sigma_color", &options.refine.bilateral_sigma_color,
                           "Refinement: bilateral NCC (COLMAP's), taps weighted by their grey difference to the "
                           "window's centre with this sigma (images in [0, 1]) and by distance (sigma: the window "
                           "radius); 0: plain NCC.");
  manager.AddDefaultOption("WTMVS.refine_planar_fill", &options.refine.planar_fill,
                           "Refinement: untextured segments left unmatched take the plane the matched pixels on and "
                           "around them agree on, inside their convex hull (a planar prior).");
  manager.AddDefaultOption("WTMVS.refine_planar_fill_max_stddev", &options.refine.planar_fill_max_stddev,
                           "Planar fill: windows with a grey standard deviation below this are untextured.");
  manager.AddDefaultOption("WTMVS.refine_planar_fill_tolerance", &options.refine.planar_fill_tolerance,
                           "Planar fill: relative depth distance within which a matched pixel agrees with a plane.");
  manager.AddDefaultOption("WTMVS.refine_segment_planes", &options.refine.segment_planes,
                           "Refinement: an untextured segment whose depths mostly lie on one plane has its pixels "
                           "near that plane moved onto it (a segment-wise smoothness prior).");
  manager.AddDefaultOption("WTMVS.refine_segment_plane_curvature_ratio",
                           &options.refine.segment_plane_curvature_ratio,
                           "Segment planes: a segment that a quadric fits with an RMS residual below this share of "
                           "the plane's is curved and keeps its depths (0: no test).");
  manager.AddDefaultOption("WTMVS.refine_geometric_segment_planes", &options.refine.geometric_segment_planes,
                           "Segment planes in the geometric pass too (with WTMVS.refine_segment_planes).");
  manager.AddDefaultOption("WTMVS.refine_segment_plane_tolerance", &options.refine.segment_plane_tolerance,
                           "Segment planes: depth distance (a share of the reference's depth range) within which a "
                           "pixel agrees with its segment's plane.");
  manager.AddDefaultOption("WTMVS.refine_segment_plane_min_share", &options.refine.segment_plane_min_share,
                           "Segment planes: the share of a segment's pixels that must agree with its plane.");
  manager.AddDefaultOption("WTMVS.refine_segment_plane_max_change", &options.refine.segment_plane_max_change,
                           "Segment planes: pixels farther from the plane than this share of the depth range keep "
                           "their depth.");
  manager.AddDefaultOption("WTMVS.overwrite", &options.overwrite, "Recompute images whose outputs exist.");
  manager.AddDefaultOption("WTMVS.image_names", &image_names, "Comma-separated subset of reference images.");
  manager.AddDefaultOption("WTMVS.shard_index", &options.shard_index, "This machine's shard (0-based).");
  manager.AddDefaultOption("WTMVS.num_shards", &options.num_shards, "Number of shards sharing the workspace.");
  manager.AddDefaultOption("WTMVS.fusion", &options.fusion,
                           "auto (colmap stereo_fusion when found, else builtin), colmap, builtin or none; "
                           "writes WORKSPACE/fused.ply.");
  manager.AddDefaultOption("WTMVS.device", &options.device, "cpu, cuda or cuda:N.");
  manager.AddDefaultOption("WTMVS.poisson_mesh", &options.poisson_mesh,
                           "Then colmap poisson_mesher into WORKSPACE/meshed-poisson.ply.");
  manager.AddDefaultOption("WTMVS.write_previews", &options.write_previews,
                           "Colour-mapped depth and confidence PNGs in stereo/previews/.");
  AddFusionOptions(&manager, &fusion_args);
  manager.AddDefaultOption("WTMVS.num_threads", &options.num_threads, "CPU threads (<= 0: all).");
  manager.AddDefaultOption("WTMVS.precision", &options.precision,
                           "Transformer matmuls: fp32, bf16, or auto (bf16 where the CPU has AMX or AVX512-BF16).");
  manager.AddDefaultOption("WTMVS.gemm_backend", &options.gemm_backend,
                           "Float32 matrix products: blas (LibTorch's BLAS, MKL), onednn, or auto (onednn on a non-Intel CPU "
                           "with AVX-512, where MKL runs AVX2 code; blas otherwise).");
}

void FinishDenseOptions(DenseOptionArgs* args) {
  model::DenseOptions& options = args->options;
  ViewOptionArgs& view_args = args->views;
    FinishViewOptions(&view_args);
  options.views = view_args.views;
  options.depth_range = view_args.depth;
  options.use_patch_match_cfg = view_args.use_patch_match_cfg;
  std::stringstream names(args->image_names);
  std::string name;
  while (std::getline(names, name, ',')) {
    if (!bridge::Trim(name).empty()) options.image_names.push_back(bridge::Trim(name));
  }
  FinishFusionOptions(args->fusion, &options.stereo_fusion, &options.builtin_fusion, &options.poisson_options);
}

int RunDense(int argc, char** argv) {
  DenseOptionArgs args;
  OptionManager manager("dense");
  manager.AddRequiredOption("workspace_path", &args.options.workspace_path,
                            "Undistorted dense workspace (colmap image_undistorter --output_type COLMAP).");
  AddDenseOptions(&manager, &args);
  return RunGuarded([&] {
    if (!manager.Parse(argc, argv)) return;
    FinishDenseOptions(&args);
    model::RunDense(args.options);
  });
}

}  // namespace wtmvs::plugin
