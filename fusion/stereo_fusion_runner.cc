#include "fusion/stereo_fusion_runner.h"

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <fstream>
#include <regex>
#include <sstream>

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

std::string FindColmapBinary() {
  const char* path = std::getenv("PATH");
  if (path == nullptr) return "";
  for (const auto& dir : bridge::Split(path, ':')) {
    const std::string candidate = bridge::JoinPaths(dir.empty() ? "." : dir, "colmap");
    if (::access(candidate.c_str(), X_OK) == 0 && bridge::FileExists(candidate)) return candidate;
  }
  return "";
}

StereoFusionResult RunStereoFusion(const std::string& workspace_path, const std::string& output_path, int num_images,
                                   const StereoFusionRunnerOptions& options) {
  options.Check();
  const std::string colmap = options.colmap_binary.empty() ? FindColmapBinary() : options.colmap_binary;
  if (colmap.empty()) bridge::ThrowInputError("colmap", "the colmap executable was not found on PATH");
  std::vector<std::string> args = {colmap, "stereo_fusion", "--workspace_path", workspace_path,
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
  result.log_path = output_path + ".log";
  const pid_t pid = ::fork();
  if (pid < 0) bridge::ThrowInputError(colmap, "cannot start a process");
  if (pid == 0) {
    // Child: stdout and stderr into the log, then exec.
    FILE* log = std::fopen(result.log_path.c_str(), "w");
    if (log) {
      ::dup2(::fileno(log), 1);
      ::dup2(::fileno(log), 2);
    }
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    ::execv(colmap.c_str(), argv.data());
    std::_Exit(127);
  }
  int status = 0;
  ::waitpid(pid, &status, 0);
  result.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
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
