#include <glog/logging.h>

#include "colmap_bridge/sparse_model.h"
#include "plugin/command_util.h"
#include "plugin/commands.h"
#include "plugin/option_manager.h"

namespace wtmvs::plugin {

void RunModelConverterImpl(const std::string& input_path, const std::string& output_path,
                           const std::string& output_type) {
  if (output_type != "BIN" && output_type != "TXT") {
    throw std::invalid_argument("--output_type must be BIN or TXT, got '" + output_type + "'");
  }
  const bridge::SparseModel model = bridge::ReadSparseModel(input_path);
  if (output_type == "BIN") {
    bridge::WriteSparseModelBinary(output_path, model);
  } else {
    bridge::WriteSparseModelText(output_path, model);
  }
  LOG(INFO) << "Converted " << model.cameras.size() << " cameras, " << model.images.size()
            << " images, " << model.points3D.size() << " points to " << output_type << " in "
            << output_path;
}

int RunModelConverter(int argc, char** argv) {
  std::string input_path, output_path, output_type;
  OptionManager manager("model_converter");
  manager.AddRequiredOption("input_path", &input_path, "Sparse model folder (.bin or .txt).");
  manager.AddRequiredOption("output_path", &output_path, "Output folder.");
  manager.AddRequiredOption("output_type", &output_type, "BIN or TXT.");
  return RunGuarded([&] {
    if (!manager.Parse(argc, argv)) return;
    RunModelConverterImpl(input_path, output_path, output_type);
  });
}

}  // namespace wtmvs::plugin
