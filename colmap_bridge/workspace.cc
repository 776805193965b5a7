#include "colmap_bridge/workspace.h"

#include <cstdlib>
#include <filesystem>
#include <stdexcept>

#include "colmap_bridge/errors.h"
#include "colmap_bridge/file_utils.h"

namespace wtmvs::bridge {

namespace {

const char* kMapDirs[] = {"depth_maps", "normal_maps", "consistency_graphs", "confidence_maps"};

}  // namespace

const char* InputTypeName(InputType type) {
  return type == InputType::kPhotometric ? "photometric" : "geometric";
}

InputType ParseInputType(const std::string& name) {
  if (name == "photometric") return InputType::kPhotometric;
  if (name == "geometric") return InputType::kGeometric;
  throw std::invalid_argument("invalid input type '" + name +
                              "' - supported values are 'photometric' and 'geometric'");
}

std::vector<PatchMatchProblemSpec> ParsePatchMatchConfig(const std::vector<std::string>& lines,
                                                         const std::string& path) {
  std::vector<std::pair<size_t, std::string>> data;  // (line number, trimmed line)
  for (size_t i = 0; i < lines.size(); ++i) {
    const std::string line = Trim(lines[i]);
    if (!line.empty() && line[0] != '#') data.emplace_back(i + 1, line);
  }
  if (data.size() % 2 != 0) {
    ThrowInputError(path, Str("line ", data.back().first, ": reference image '",
                              data.back().second, "' has no line with its source images"));
  }
  std::vector<PatchMatchProblemSpec> problems;
  for (size_t i = 0; i < data.size(); i += 2) {
    PatchMatchProblemSpec problem;
    problem.ref_name = data[i].second;
    const std::string& src = data[i + 1].second;
    const size_t line_no = data[i + 1].first;
    std::vector<std::string> parts = Split(src, ',');
    for (auto& part : parts) part = Trim(part);
    if (parts.size() == 1 && parts[0] == "__all__") {
      problem.sources = PatchMatchProblemSpec::Sources::kAll;
    } else if (!parts.empty() && parts[0] == "__auto__") {
      char* end = nullptr;
      const long n = parts.size() == 2 ? std::strtol(parts[1].c_str(), &end, 10) : 0;
      if (parts.size() != 2 || parts[1].empty() || *end != '\0' || n <= 0) {
        ThrowInputError(path, Str("line ", line_no, ": expected \"__auto__, N\" with N > 0, got '",
                                  src, "'"));
      }
      problem.sources = PatchMatchProblemSpec::Sources::kAuto;
      problem.num_auto = static_cast<int>(n);
    } else {
      problem.sources = PatchMatchProblemSpec::Sources::kList;
      for (const auto& name : parts) {
        if (name.empty()) ThrowInputError(path, Str("line ", line_no, ": empty source image name"));
        problem.src_names.push_back(name);
      }
    }
    problems.push_back(std::move(problem));
  }
  return problems;
}

std::vector<PatchMatchProblemSpec> ReadPatchMatchConfig(const std::string& path) {
  return ParsePatchMatchConfig(ReadTextLines(path), path);
}

void WritePatchMatchConfig(const std::string& path,
                           const std::vector<PatchMatchProblemSpec>& problems) {
  WriteFileAtomically(
      path,
      [&](std::ostream& out) {
        for (const auto& problem : problems) {
          out << problem.ref_name << "\n";
          switch (problem.sources) {
            case PatchMatchProblemSpec::Sources::kAll: out << "__all__\n"; break;
            case PatchMatchProblemSpec::Sources::kAuto:
              out << "__auto__, " << problem.num_auto << "\n";
              break;
            case PatchMatchProblemSpec::Sources::kList:
              for (size_t i = 0; i < problem.src_names.size(); ++i) {
                out << (i ? ", " : "") << problem.src_names[i];
              }
              out << "\n";
              break;
          }
        }
      },
      /*binary=*/false);
}

std::vector<std::string> ReadFusionConfig(const std::string& path) {
  std::vector<std::string> names;
  for (const auto& line : ReadTextLines(path)) {
    const std::string name = Trim(line);
    if (!name.empty()) names.push_back(name);
  }
  return names;
}

void WriteFusionConfig(const std::string& path, const std::vector<std::string>& names) {
  WriteFileAtomically(
      path,
      [&](std::ostream& out) {
        for (const auto& name : names) out << name << "\n";
      },
      /*binary=*/false);
}

Workspace::Workspace(std::string path) : path_(std::move(path)) {
  if (!DirExists(path_)) ThrowInputError(path_, "workspace folder does not exist");
  if (!DirExists(ImagesDir())) {
    ThrowInputError(ImagesDir(), "missing images/ folder; is this an undistorted workspace "
                                 "(colmap image_undistorter --output_type COLMAP)?");
  }
  if (!DirExists(SparseDir())) {
    ThrowInputError(SparseDir(), "missing sparse/ folder; is this an undistorted workspace "
                                 "(colmap image_undistorter --output_type COLMAP)?");
  }
}

std::string Workspace::ImagesDir() const { return JoinPaths(path_, "images"); }
std::string Workspace::SparseDir() const { return JoinPaths(path_, "sparse"); }
std::string Workspace::StereoDir() const { return JoinPaths(path_, "stereo"); }
std::string Workspace::ImagePath(const std::string& name) const {
  return JoinPaths(ImagesDir(), name);
}
std::string Workspace::DepthMapPath(const std::string& name, InputType type) const {
  return JoinPaths(StereoDir(), Str("depth_maps/", name, ".", InputTypeName(type), ".bin"));
}
std::string Workspace::NormalMapPath(const std::string& name, InputType type) const {
  return JoinPaths(StereoDir(), Str("normal_maps/", name, ".", InputTypeName(type), ".bin"));
}
std::string Workspace::ConsistencyGraphPath(const std::string& name, InputType type) const {
  return JoinPaths(StereoDir(), Str("consistency_graphs/", name, ".", InputTypeName(type), ".bin"));
}
std::string Workspace::ConfidenceMapPath(const std::string& name) const {
  return JoinPaths(StereoDir(), Str("confidence_maps/", name, ".bin"));
}
std::string Workspace::PatchMatchConfigPath() const {
  return JoinPaths(StereoDir(), "patch-match.cfg");
}
std::string Workspace::FusionConfigPath() const { return JoinPaths(StereoDir(), "fusion.cfg"); }

const SparseModel& Workspace::Model() const {
  if (!model_loaded_) {
    model_ = ReadSparseModel(SparseDir());
    model_loaded_ = true;
  }
  return model_;
}

std::vector<std::string> Workspace::ImageNames() const {
  std::vector<std::string> names;
  for (const auto& [id, image] : Model().images) names.push_back(image.name);
  return names;
}

void Workspace::CheckImagesExist() const {
  std::vector<std::string> missing;
  for (const auto& name : ImageNames()) {
    if (!FileExists(ImagePath(name))) missing.push_back(name);
  }
  if (!missing.empty()) {
    std::string list;
    for (size_t i = 0; i < missing.size() && i < 5; ++i) list += (i ? ", " : "") + missing[i];
    if (missing.size() > 5) list += Str(", ... (", missing.size(), " in all)");
    ThrowInputError(ImagesDir(), "missing image files for images of the sparse model: " + list);
  }
}

void Workspace::CreateStereoDirs() const {
  for (const char* dir : kMapDirs) {
    const std::string base = JoinPaths(StereoDir(), dir);
    CreateDirs(base);
    for (const auto& name : ImageNames()) {
      const std::filesystem::path parent = std::filesystem::path(name).parent_path();
      if (!parent.empty()) CreateDirs(JoinPaths(base, parent.string()));
    }
  }
}

std::vector<std::string> Workspace::ReadCheckedFusionConfig() const {
  const std::string path = FusionConfigPath();
  std::vector<std::string> names = ReadFusionConfig(path);
  for (const auto& name : names) Model().ImageIdByName(name, path);
  return names;
}

}  // namespace wtmvs::bridge
