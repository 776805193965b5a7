#include "tests/testing/testing.h"

#include <unistd.h>

#include <array>
#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <sstream>
#include <stdexcept>
#include <vector>

#include "colmap_bridge/file_utils.h"

namespace wtmvs::testing {

namespace {

std::mutex& TestDirsMutex() {
  static std::mutex m;
  return m;
}

std::vector<std::string>& TestDirs() {
  static std::vector<std::string> dirs;
  return dirs;
}

}  // namespace

std::string CreateTestDir() {
  static std::atomic<int> counter{0};
  const char* tmp = std::getenv("TMPDIR");
  const std::string base = (tmp && *tmp) ? tmp : "/tmp";
  const std::string dir = base + "/wtmvs_test_" + std::to_string(::getpid()) + "_" +
                          std::to_string(counter++);
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  std::lock_guard<std::mutex> lock(TestDirsMutex());
  TestDirs().push_back(dir);
  return dir;
}

int RemoveTestDirs() {
  std::lock_guard<std::mutex> lock(TestDirsMutex());
  int removed = 0;
  for (const std::string& dir : TestDirs()) {
    std::error_code error;
    if (std::filesystem::remove_all(dir, error) > 0 && !error) ++removed;
  }
  TestDirs().clear();
  return removed;
}

std::string ColmapBinary() {
  static const std::string path = [] {
    std::string output;
    if (RunCommand("command -v colmap", &output) != 0) return std::string();
    return bridge::Trim(output);
  }();
  return path;
}

namespace {

bool EnvIsOne(const char* name) {
  const char* v = std::getenv(name);
  return v != nullptr && std::string(v) == "1";
}

}  // namespace

bool ToolsRequired() { return EnvIsOne("WTMVS_REQUIRE_TOOLS"); }

bool CudaRequired() { return EnvIsOne("WTMVS_REQUIRE_CUDA"); }

int RunCommand(const std::string& command, std::string* output) {
  const std::string full = command + " 2>&1";
  FILE* pipe = ::popen(full.c_str(), "r");
  if (pipe == nullptr) return -1;
  std::array<char, 4096> buffer;
  std::string text;
  size_t n;
  while ((n = std::fread(buffer.data(), 1, buffer.size(), pipe)) > 0) text.append(buffer.data(), n);
  const int status = ::pclose(pipe);
  if (output) *output = text;
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

std::vector<uint8_t> ReadBytes(const std::string& path) { return bridge::ReadFileBytes(path); }

void WriteBytes(const std::string& path, const std::vector<uint8_t>& bytes) {
  std::ofstream file(path, std::ios::binary | std::ios::trunc);
  file.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
}

bridge::SparseModel MakeGridModel(int num_images, int num_points) {
  bridge::SparseModel model;
  bridge::Camera camera;
  camera.camera_id = 1;
  camera.model_id = 1;
  camera.width = 64;
  camera.height = 48;
  camera.params = {60, 60, 32, 24};
  model.cameras.emplace(1, camera);
  for (int i = 0; i < num_images; ++i) {
    bridge::Image image;
    image.image_id = static_cast<bridge::image_t>(i + 1);
    image.camera_id = 1;
    image.name = "img" + std::to_string(i) + ".png";
    // Centres at x = 0.4 i, looking along +z at the plane z = 5.
    image.tvec = Eigen::Vector3d(-0.4 * i, 0, 0);
    model.images.emplace(image.image_id, image);
  }
  for (int p = 0; p < num_points; ++p) {
    bridge::Point3D point;
    point.point3D_id = static_cast<bridge::point3D_t>(p + 1);
    point.xyz = Eigen::Vector3d(-1.0 + 0.2 * (p % 10) + 0.6, -0.8 + 0.2 * (p / 10), 5.0 + 0.01 * p);
    point.color = {static_cast<uint8_t>(p), 100, 200};
    point.error = 0.25;
    for (auto& [id, image] : model.images) {
      const Eigen::Vector3d x = image.RotationMatrix() * point.xyz + image.tvec;
      bridge::Point2D p2;
      p2.x = 60 * x.x() / x.z() + 32 + 0.5;
      p2.y = 60 * x.y() / x.z() + 24 + 0.5;
      p2.point3D_id = point.point3D_id;
      point.track.push_back({id, static_cast<bridge::point2D_t>(image.points2D.size())});
      image.points2D.push_back(p2);
    }
    model.points3D.emplace(point.point3D_id, point);
  }
  return model;
}

}  // namespace wtmvs::testing
