#include "colmap_bridge/colmap_process.h"

#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <deque>
#include <fstream>

#include "colmap_bridge/errors.h"
#include "colmap_bridge/file_utils.h"

namespace wtmvs::bridge {

std::string FindColmapBinary() {
  const char* path = std::getenv("PATH");
  if (path == nullptr) return "";
  for (const auto& dir : Split(path, ':')) {
    const std::string candidate = JoinPaths(dir.empty() ? "." : dir, "colmap");
    if (::access(candidate.c_str(), X_OK) == 0 && FileExists(candidate)) return candidate;
  }
  return "";
}

ColmapRun RunColmap(const std::vector<std::string>& args, const std::string& log_path, const std::string& binary) {
  const std::string colmap = binary.empty() ? FindColmapBinary() : binary;
  if (colmap.empty()) ThrowInputError("colmap", "the colmap executable was not found on PATH");
  std::vector<std::string> argv_strings = {colmap};
  argv_strings.insert(argv_strings.end(), args.begin(), args.end());
  ColmapRun run;
  run.log_path = log_path;
  const pid_t pid = ::fork();
  if (pid < 0) ThrowInputError(colmap, "cannot start a process");
  if (pid == 0) {
    // Child: stdout and stderr into the log, then exec.
    FILE* log = std::fopen(log_path.c_str(), "w");
    if (log) {
      ::dup2(::fileno(log), 1);
      ::dup2(::fileno(log), 2);
    }
    std::vector<char*> argv;
    for (auto& a : argv_strings) argv.push_back(a.data());
    argv.push_back(nullptr);
    ::execv(colmap.c_str(), argv.data());
    std::_Exit(127);
  }
  int status = 0;
  ::waitpid(pid, &status, 0);
  run.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return run;
}

ColmapRun RunColmapOrThrow(const std::string& what, const std::vector<std::string>& args, const std::string& log_path,
                           const std::string& binary) {
  const ColmapRun run = RunColmap(args, log_path, binary);
  if (run.exit_code != 0) {
    std::ifstream log(log_path);
    std::deque<std::string> tail;
    for (std::string line; std::getline(log, line);) {
      tail.push_back(line);
      if (tail.size() > 5) tail.pop_front();
    }
    std::string last;
    for (const auto& line : tail) last += "\n  " + line;
    ThrowInputError(log_path, Str("colmap ", what, " failed (exit ", run.exit_code, "); last lines:", last));
  }
  return run;
}

}  // namespace wtmvs::bridge
