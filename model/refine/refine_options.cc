#include "model/refine/refine_options.h"

#include "colmap_bridge/errors.h"

namespace wtmvs::model {

using bridge::Str;

void RefineOptions::Check() const {
  bridge::CheckOption(num_iterations >= 0, Str("WTMVS.refine_iterations must be >= 0, got ", num_iterations));
  bridge::CheckOption(init == "network" || init == "random",
                      "WTMVS.refine_init must be network or random, got '" + init + "'");
  bridge::CheckOption(window_radius >= 1 && window_radius <= 10,
                      Str("WTMVS.refine_window_radius must be in [1, 10], got ", window_radius));
  bridge::CheckOption(window_step >= 1 && window_step <= window_radius,
                      Str("WTMVS.refine_window_step must be in [1, refine_window_radius], got ", window_step));
  bridge::CheckOption(num_best_sources >= 1, Str("WTMVS.refine_num_best_sources must be >= 1, got ", num_best_sources));
  bridge::CheckOption(max_sources >= 0, Str("WTMVS.refine_max_sources must be >= 0, got ", max_sources));
  bridge::CheckOption(geometric_max_sources >= 0,
                      Str("WTMVS.refine_geometric_max_sources must be >= 0, got ", geometric_max_sources));
  bridge::CheckOption(pixel_sources == 0 || pixel_sources >= num_best_sources,
                      Str("WTMVS.refine_pixel_sources must be 0 or at least refine_num_best_sources, got ",
                          pixel_sources));
  bridge::CheckOption(max_cost >= 0 && max_cost <= 2, Str("WTMVS.refine_max_cost must be in [0, 2], got ", max_cost));
  bridge::CheckOption(depth_perturbation >= 0 && depth_perturbation < 1,
                      Str("WTMVS.refine_depth_perturbation must be in [0, 1), got ", depth_perturbation));
  bridge::CheckOption(normal_perturbation_deg >= 0 && normal_perturbation_deg <= 90,
                      Str("WTMVS.refine_normal_perturbation_deg must be in [0, 90], got ", normal_perturbation_deg));
  bridge::CheckOption(trust_confidence >= 0, Str("WTMVS.refine_trust_confidence must be >= 0, got ", trust_confidence));
  bridge::CheckOption(trust_band >= 0 && trust_band < 1, Str("WTMVS.refine_trust_band must be in [0, 1), got ", trust_band));
  bridge::CheckOption(geometric_iterations >= 0,
                      Str("WTMVS.refine_geometric_iterations must be >= 0, got ", geometric_iterations));
  bridge::CheckOption(geometric_weight >= 0, Str("WTMVS.refine_geometric_weight must be >= 0, got ", geometric_weight));
  bridge::CheckOption(geometric_max_error > 0,
                      Str("WTMVS.refine_geometric_max_error must be > 0, got ", geometric_max_error));
  bridge::CheckOption(bilateral_sigma_color >= 0,
                      Str("WTMVS.refine_bilateral_sigma_color must be >= 0, got ", bilateral_sigma_color));
  bridge::CheckOption(planar_fill_max_stddev >= 0,
                      Str("WTMVS.refine_planar_fill_max_stddev must be >= 0, got ", planar_fill_max_stddev));
  bridge::CheckOption(planar_fill_tolerance > 0 && planar_fill_tolerance < 1,
                      Str("WTMVS.refine_planar_fill_tolerance must be in (0, 1), got ", planar_fill_tolerance));
  bridge::CheckOption(segment_plane_tolerance > 0 && segment_plane_tolerance < 1,
                      Str("WTMVS.refine_segment_plane_tolerance must be in (0, 1), got ", segment_plane_tolerance));
  bridge::CheckOption(segment_plane_min_share > 0 && segment_plane_min_share <= 1,
                      Str("WTMVS.refine_segment_plane_min_share must be in (0, 1], got ", segment_plane_min_share));
  bridge::CheckOption(segment_plane_max_change > 0 && segment_plane_max_change < 1,
                      Str("WTMVS.refine_segment_plane_max_change must be in (0, 1), got ", segment_plane_max_change));
  bridge::CheckOption(segment_plane_curvature_ratio >= 0 && segment_plane_curvature_ratio <= 1,
                      Str("WTMVS.refine_segment_plane_curvature_ratio must be in [0, 1], got ",
                          segment_plane_curvature_ratio));
  bridge::CheckOption(min_texture_stddev >= 0, Str("WTMVS.refine_min_texture_stddev must be >= 0, got ", min_texture_stddev));
}

}  // namespace wtmvs::model
