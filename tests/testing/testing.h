// Test helpers: scratch folders, the real `colmap` binary, shell commands,
// and small hand-built sparse models.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "colmap_bridge/sparse_model.h"

namespace wtmvs::testing {

// A new empty folder under $TMPDIR (or /tmp), unique per call.
std::string CreateTestDir();
// Removes every folder CreateTestDir made in this process and returns how
// many (the test main calls it when all tests passed and WTMVS_KEEP_TEST_DIRS
// is not 1, so a full run no longer leaves ~1 GB of scratch behind; a failed
// run keeps its folders for inspection).
int RemoveTestDirs();

// Path of the `colmap` binary, or "" if absent.
std::string ColmapBinary();
// True when WTMVS_REQUIRE_TOOLS=1 (set by the README's test command and CI):
// tests that need an external tool (colmap, a Python with torch) then fail
// instead of skipping when it is absent.
bool ToolsRequired();
// WTMVS_REQUIRE_CUDA=1: tests of the CUDA device fail instead of skipping
// where LibTorch sees no GPU (examples/device/run_device_checks.sh sets it).
bool CudaRequired();

// Runs a shell command, capturing stdout and stderr into *output.
int RunCommand(const std::string& command, std::string* output = nullptr);

// Reads the whole file as bytes / writes bytes.
std::vector<uint8_t> ReadBytes(const std::string& path);
void WriteBytes(const std::string& path, const std::vector<uint8_t>& bytes);

// A small model: cameras of several models, `num_images` images on a line
// looking at a grid of points with full tracks.
bridge::SparseModel MakeGridModel(int num_images = 4, int num_points = 50);

// argc / argv for a parser, from strings (argv[0] included).
struct Argv {
  explicit Argv(std::vector<std::string> a) : strings(std::move(a)) {
    for (auto& s : strings) ptrs.push_back(s.data());
  }
  int argc() { return static_cast<int>(ptrs.size()); }
  char** argv() { return ptrs.data(); }
  std::vector<std::string> strings;
  std::vector<char*> ptrs;
};


}  // namespace wtmvs::testing

// Skips (or, when the colmap binary is required, fails) a test without colmap.
#define WTMVS_REQUIRE_COLMAP_OR_SKIP()                                              \
  do {                                                                              \
    if (::wtmvs::testing::ColmapBinary().empty()) {                                 \
      if (::wtmvs::testing::ToolsRequired()) FAIL() << "colmap binary not found";  \
      GTEST_SKIP() << "colmap binary not found";                                    \
    }                                                                               \
  } while (0)
