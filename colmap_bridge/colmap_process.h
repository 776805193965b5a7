// Runs the `colmap` executable (stereo_fusion, poisson_mesher, SfM steps):
// found on PATH, output captured to a log file, exit status returned.
#pragma once

#include <string>
#include <vector>

namespace wtmvs::bridge {

// Path of `colmap` on PATH, or "".
std::string FindColmapBinary();

struct ColmapRun {
  int exit_code = -1;    // -1: killed by a signal
  std::string log_path;  // stdout and stderr of the run
};

// Runs `binary args...` ("" binary: FindColmapBinary(); throws InputError if
// none) with stdout and stderr going to log_path. Waits for it.
ColmapRun RunColmap(const std::vector<std::string>& args, const std::string& log_path,
                    const std::string& binary = "");

// RunColmap, throwing InputError naming `what` and the log (with its last
// lines) unless the exit code is 0.
ColmapRun RunColmapOrThrow(const std::string& what, const std::vector<std::string>& args,
                           const std::string& log_path, const std::string& binary = "");

}  // namespace wtmvs::bridge
