// Runs COLMAP's own `colmap stereo_fusion` on a workspace whose maps we wrote.
#pragma once

#include <string>
#include <utility>
#include <vector>

namespace wtmvs::fusion {

struct StereoFusionRunnerOptions {
  // The colmap executable; "" searches PATH.
  std::string colmap_binary;
  std::string input_type = "geometric";
  // Passed through as --StereoFusion.NAME VALUE.
  std::vector<std::pair<std::string, std::string>> stereo_fusion_options;
  // COLMAP's default is 5; automatic_reconstructor clamps it to the number
  // of images + 1, and so do we (min(value, num_images + 1)).
  int min_num_pixels = 5;

  void Check() const;  // throws std::invalid_argument
};

struct StereoFusionResult {
  int exit_code = -1;
  long long num_points = -1;  // from COLMAP's "Number of fused points" line
  std::string log_path;       // COLMAP's output
};

// Runs colmap stereo_fusion --workspace_path W --output_path OUTPUT for a
// workspace with `num_images` fused images; the log goes next to the output
// (OUTPUT.log). Throws bridge::InputError if colmap cannot be found.
StereoFusionResult RunStereoFusion(const std::string& workspace_path, const std::string& output_path, int num_images,
                                   const StereoFusionRunnerOptions& options);

struct PoissonMesherResult {
  int exit_code = -1;
  std::string log_path;
};

// Runs colmap poisson_mesher --input_path INPUT --output_path OUTPUT with
// --PoissonMeshing.NAME VALUE pass-through (log: OUTPUT.log). Throws
// bridge::InputError naming the log if it fails.
PoissonMesherResult RunPoissonMesher(const std::string& input_path, const std::string& output_path,
                                     const std::vector<std::pair<std::string, std::string>>& poisson_options = {},
                                     const std::string& colmap_binary = "");

}  // namespace wtmvs::fusion
