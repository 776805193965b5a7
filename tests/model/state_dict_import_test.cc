#include "model/state_dict_import.h"

#include <fstream>

#include <gtest/gtest.h>

#include "colmap_bridge/errors.h"
#include "model/wtmvsnet.h"
#include "tests/testing/testing.h"

namespace wtmvs::model {
namespace {

// A Python with torch: Debian's python3-torch, else the project's .venv.
std::string PythonWithTorch() {
  for (const std::string& python : {std::string("/usr/bin/python3"), std::string(WTMVS_SOURCE_DIR "/.venv/bin/python")}) {
    if (testing::RunCommand(python + " -c 'import torch'") == 0) return python;
  }
  return "";
}

TEST(StateDictImport, TransMvsNetNamedFileFromPythonLoadsExactly) {
  const std::string python = PythonWithTorch();
  if (python.empty()) {
    if (testing::ToolsRequired()) FAIL() << "no Python with torch (install python3-torch)";
    GTEST_SKIP() << "no Python with torch";
  }
  const std::string dir = testing::CreateTestDir();
  WtMvsNetOptions options = WtMvsNetOptions::Tiny();
  options.regularizer = Regularizer::kCnn3d;
  WtMvsNet net(options);
  std::vector<std::pair<std::string, torch::Tensor>> tensors;
  for (const auto& p : net->named_parameters()) tensors.emplace_back(p.key(), p.value());
  for (const auto& b : net->named_buffers()) {
    if (b.value().is_floating_point()) tensors.emplace_back(b.key(), b.value());
  }
  {
    std::ofstream names(dir + "/names.txt");
    for (const auto& [name, t] : tensors) {
      names << name;
      for (int64_t d : t.sizes()) names << " " << d;
      names << "\n";
    }
  }
  std::string log;
  ASSERT_EQ(testing::RunCommand(python + " " WTMVS_SOURCE_DIR "/tests/model/make_state_dict.py " + dir +
                                    "/names.txt " + dir + "/sd.pt",
                                &log),
            0)
      << log;
  const ImportReport report = ImportStateDict(dir + "/sd.pt", *net, KeyMapByName("transmvsnet"), /*strict=*/false);
  EXPECT_EQ(report.loaded.size(), tensors.size());
  EXPECT_TRUE(report.mismatched.empty());
  EXPECT_EQ(report.unexpected.size(), 2u);  // the FMT and DCN keys
  // Integer buffers (BatchNorm's num_batches_tracked) are not in the file.
  for (const auto& name : report.missing) EXPECT_NE(name.find("num_batches_tracked"), std::string::npos) << name;
  for (size_t k = 0; k < tensors.size(); ++k) {
    const torch::Tensor expected =
        (torch::arange(tensors[k].second.numel(), torch::kFloat32) * 1e-3 + static_cast<double>(k)).view(tensors[k].second.sizes());
    ASSERT_TRUE(torch::equal(tensors[k].second, expected)) << tensors[k].first;
  }
  EXPECT_THROW(ImportStateDict(dir + "/sd.pt", *net, KeyMapByName("transmvsnet"), /*strict=*/true), bridge::InputError);
}

TEST(StateDictImport, GarbageIsAClearError) {
  const std::string dir = testing::CreateTestDir();
  testing::WriteBytes(dir + "/x.pt", {1, 2, 3});
  WtMvsNet net(WtMvsNetOptions::Tiny());
  try {
    ImportStateDict(dir + "/x.pt", *net, {}, false);
    FAIL();
  } catch (const bridge::InputError& e) {
    EXPECT_EQ(e.path(), dir + "/x.pt");
  }
  EXPECT_THROW(KeyMapByName("nope"), std::invalid_argument);
}

}  // namespace
}  // namespace wtmvs::model
