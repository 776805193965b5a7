#include "model/default_weights.h"

#include <filesystem>
#include <system_error>
#include <vector>

#include "colmap_bridge/errors.h"
#include "colmap_bridge/file_utils.h"

namespace wtmvs::model {

namespace {

constexpr char kWeightsName[] = "wtmvsnet_synth.ckpt";

// PREFIX of an installed PREFIX/bin/colmap-wtmvs.
std::string ExecutablePrefix() {
  std::error_code ec;
  const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (ec) return "";
  return exe.parent_path().parent_path().string();
}

}  // namespace

std::string DefaultCheckpointPath() {
  std::vector<std::string> candidates;
  const std::string prefix = ExecutablePrefix();
  if (!prefix.empty()) candidates.push_back(bridge::JoinPaths(prefix, std::string("share/colmap-wtmvs/") + kWeightsName));
  candidates.push_back(std::string(WTMVS_INSTALL_WEIGHTS_DIR) + "/" + kWeightsName);
  candidates.push_back(std::string(WTMVS_SOURCE_WEIGHTS_DIR) + "/" + kWeightsName);
  for (const auto& path : candidates) {
    if (bridge::FileExists(path)) return path;
  }
  std::string searched;
  for (const auto& path : candidates) searched += (searched.empty() ? "" : ", ") + path;
  bridge::ThrowInputError(candidates.back(), "default weights not found (searched " + searched +
                                                 "); pass --WTMVS.checkpoint");
  return "";
}

std::string ResolveCheckpoint(const std::string& checkpoint) {
  return checkpoint.empty() ? DefaultCheckpointPath() : checkpoint;
}

}  // namespace wtmvs::model
