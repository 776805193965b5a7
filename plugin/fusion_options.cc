#include "plugin/fusion_options.h"

#include <map>
#include <stdexcept>
#include <string>

namespace wtmvs::plugin {

namespace {

// Read by both fusions, then by colmap stereo_fusion only.
const char* const kSharedFusionOptions[] = {"max_reproj_error",    "max_depth_error", "max_normal_error",
                                            "max_traversal_depth", "max_num_pixels",  "check_num_images"};
const char* const kColmapOnlyFusionOptions[] = {"num_threads", "use_cache", "cache_size", "max_image_size"};
const char* const kPoissonOptions[] = {"depth", "trim", "point_weight", "color", "num_threads"};

double ParseNumber(const std::string& name, const std::string& value) {
  try {
    size_t used = 0;
    const double v = std::stod(value, &used);
    if (used == value.size()) return v;
  } catch (const std::exception&) {
  }
  throw std::invalid_argument("--StereoFusion." + name + " must be a number, got '" + value + "'");
}

}  // namespace

void AddFusionOptions(OptionManager* manager, FusionOptionArgs* args, bool builtin_only) {
  for (const char* name : kSharedFusionOptions) {
    args->stereo_fusion[name] = "";
    manager->AddDefaultOption(std::string("StereoFusion.") + name, &args->stereo_fusion[name],
                              "colmap stereo_fusion's option, read by the built-in fusion too (\"\": COLMAP's "
                              "default).");
  }
  if (!builtin_only) {
    for (const char* name : kColmapOnlyFusionOptions) {
      args->stereo_fusion[name] = "";
      manager->AddDefaultOption(std::string("StereoFusion.") + name, &args->stereo_fusion[name],
                                "Passed to colmap stereo_fusion only (\"\": COLMAP's default).");
    }
  }
  manager->AddDefaultOption("WTMVS.fusion_preset", &args->preset,
                            "Fusion defaults: dense (max_traversal_depth 2, min_num_pixels 2) or colmap (COLMAP's "
                            "own); explicit --StereoFusion.* options override it.");
  manager->AddDefaultOption("StereoFusion.min_num_pixels", &args->min_num_pixels,
                            "Pixels (about: agreeing views) per fused point, clamped to the number of images + 1 "
                            "(-1: the preset's, dense 2, colmap 5).");
  manager->AddDefaultOption("WTMVS.fusion_mode", &args->mode,
                            "Built-in fusion: standard (COLMAP's traversal) or dynamic (dynamic consistency).");
  if (builtin_only) return;
  for (const char* name : kPoissonOptions) {
    args->poisson[name] = "";
    manager->AddDefaultOption(std::string("PoissonMeshing.") + name, &args->poisson[name],
                              "Passed to colmap poisson_mesher (\"\": COLMAP's default).");
  }
}

void FinishFusionOptions(const FusionOptionArgs& args, fusion::StereoFusionRunnerOptions* colmap,
                         fusion::BuiltinFusionOptions* builtin,
                         std::vector<std::pair<std::string, std::string>>* poisson) {
  if (args.preset != "dense" && args.preset != "colmap") {
    throw std::invalid_argument("--WTMVS.fusion_preset must be dense or colmap, got '" + args.preset + "'");
  }
  if (args.min_num_pixels < -1 || args.min_num_pixels == 0) {
    throw std::invalid_argument("--StereoFusion.min_num_pixels must be >= 1 (or -1: the preset's), got " +
                                std::to_string(args.min_num_pixels));
  }
  const bool dense = args.preset == "dense";
  std::map<std::string, std::string> values = args.stereo_fusion;
  if (dense && values["max_traversal_depth"].empty()) values["max_traversal_depth"] = "2";
  const int min_num_pixels = args.min_num_pixels > 0 ? args.min_num_pixels : (dense ? 2 : 5);
  colmap->min_num_pixels = min_num_pixels;
  builtin->min_num_pixels = min_num_pixels;
  builtin->mode = args.mode;
  for (const auto& [name, value] : values) {
    if (value.empty()) continue;
    colmap->stereo_fusion_options.emplace_back(name, value);
    if (name == "max_reproj_error") builtin->max_reproj_error = ParseNumber(name, value);
    if (name == "max_depth_error") builtin->max_depth_error = ParseNumber(name, value);
    if (name == "max_normal_error") builtin->max_normal_error = ParseNumber(name, value);
    if (name == "max_traversal_depth") builtin->max_traversal_depth = static_cast<int>(ParseNumber(name, value));
    if (name == "max_num_pixels") builtin->max_num_pixels = static_cast<int>(ParseNumber(name, value));
    if (name == "check_num_images") builtin->check_num_images = static_cast<int>(ParseNumber(name, value));
  }
  for (const auto& [name, value] : args.poisson) {
    if (!value.empty()) poisson->emplace_back(name, value);
  }
}

}  // namespace wtmvs::plugin
