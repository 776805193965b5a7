#include "fusion/stereo_fusion_runner.h"

#include <algorithm>
#include <cstdlib>
#include <fstream>
#include <regex>
#include <sstream>

#include "colmap_bridge/colmap_process.h"
#include "colmap_bridge/errors.h"
#include "colmap_bridge/file_utils.h"

namespace wtmvs::fusion {

void StereoFusionRunnerOptions::Check() const {
  bridge::CheckOption(input_type == "geometric" || input_type == "photometric",
                      "input_type must be geometric or photometric");
  bridge::CheckOption(min_num_pixels >= 1, "min_num_pixels must be >= 1");
  for (const auto& [name, value] : stereo_fusion_options) {
    bridge::CheckOption(!name.empty() && name.find_first_of(" \t=") == std::string::npos,
                        "invalid StereoFusion option name '" + name + "'");
  }
}

PoissonMesherResult RunPoissonMesher(const std::string& input_path, const std::string& output_path,
                                    const std::vector<std::pair<std::string, std::string>>& poisson_options,
                                    const std::string& colmap_binary) {
  std::vector<std::string> args = {"poisson_mesher", "--input_path", input_path, "--output_path", output_path};
  for (const auto& [name, value] : poisson_options) {
    args.push_back("--PoissonMeshing." + name);
    args.push_back(value);
  }
  const bridge::ColmapRun run = bridge::RunColmapOrThrow("poisson_mesher", args, output_path + ".log", colmap_binary);
  PoissonMesherResult result;
  result.log_path = run.log_path;
  result.exit_code = run.exit_code;
  return result;
}

StereoFusionResult RunStereoFusion(const std::string& workspace_path, const std::string& output_path, int num_images,
                                   const StereoFusionRunnerOptions& options) {
  options.Check();
  const std::string colmap = options.colmap_binary.empty() ? bridge::FindColmapBinary() : options.colmap_binary;
  if (colmap.empty()) bridge::ThrowInputError("colmap", "the colmap executable was not found on PATH");
  std::vector<std::string> args = {"stereo_fusion", "--workspace_path", workspace_path,
                                   "--input_type", options.input_type, "--output_path", output_path};
  bool has_min_pixels = false;
  for (const auto& [name, value] : options.stereo_fusion_options) {
    args.push_back("--StereoFusion." + name);
    args.push_back(value);
    has_min_pixels |= name == "min_num_pixels";
  }
  if (!has_min_pixels) {
    args.push_back("--StereoFusion.min_num_pixels");
    args.push_back(std::to_string(std::min(options.min_num_pixels, num_images + 1)));
  }
  StereoFusionResult result;
  const bridge::ColmapRun run = bridge::RunColmap(args, output_path + ".log", colmap);
  result.log_path = run.log_path;
  result.exit_code = run.exit_code;
  std::ifstream log(result.log_path);
  std::string line;
  const std::regex fused("Number of fused points: ([0-9]+)");
  while (std::getline(log, line)) {
    std::smatch m;
    if (std::regex_search(line, m, fused)) result.num_points = std::stoll(m[1]);
  }
  return result;
}

}  // namespace wtmvs::fusion
