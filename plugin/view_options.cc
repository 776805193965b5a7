#include "plugin/view_options.h"

namespace wtmvs::plugin {

void AddViewOptions(OptionManager* manager, ViewOptionArgs* args) {
  manager->AddDefaultOption("WTMVS.use_patch_match_cfg", &args->use_patch_match_cfg,
                            "Take reference images and explicit source lists from stereo/patch-match.cfg when it "
                            "exists.");
  manager->AddDefaultOption("WTMVS.view_selection", &args->view_rule,
                            "Source-view rule: colmap (shared points, 75th-percentile angle) or mvsnet (pair.txt "
                            "score).");
  manager->AddDefaultOption("WTMVS.num_src_images", &args->views.num_src_images, "Source images per reference image.");
  manager->AddDefaultOption("WTMVS.min_triangulation_angle", &args->views.min_triangulation_angle,
                            "colmap rule: minimum 75th-percentile triangulation angle (degrees).");
  manager->AddDefaultOption("WTMVS.depth_range_rule", &args->depth_rule,
                            "Depth range rule: colmap (1%/99% x0.75/x1.25) or mvsnet (3%/10% trimmed means).");
  manager->AddDefaultOption("WTMVS.depth_min", &args->depth.depth_min,
                            "Override of the minimum depth for every image (<= 0: from sparse).");
  manager->AddDefaultOption("WTMVS.depth_max", &args->depth.depth_max,
                            "Override of the maximum depth for every image (<= 0: from sparse).");
  manager->AddDefaultOption("WTMVS.depth_range_min_num_points", &args->depth.min_num_points,
                            "Fewer sparse points per image trigger the documented fallback.");
}

void FinishViewOptions(ViewOptionArgs* args) {
  args->views.rule = bridge::ParseViewSelectionRule(args->view_rule);
  args->depth.rule = bridge::ParseDepthRangeRule(args->depth_rule);
}

}  // namespace wtmvs::plugin
