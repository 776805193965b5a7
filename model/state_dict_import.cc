#include "model/state_dict_import.h"

#include <map>
#include <sstream>

#include "colmap_bridge/errors.h"
#include "colmap_bridge/file_utils.h"

namespace wtmvs::model {

KeyMap KeyMapByName(const std::string& name) {
  if (name == "identity") return {};
  if (name == "transmvsnet") {
    return {{"FMT_with_pathway.dim_reduction_1.", "reduce1."},
            {"FMT_with_pathway.dim_reduction_2.", "reduce2."},
            {"FMT_with_pathway.smooth_1.", "smooth1."},
            {"FMT_with_pathway.smooth_2.", "smooth2."},
            {"cost_regularization.", "regularizers."},
            {"DepthNet.pixel_wise_net.", "cost_volume.pixelwise."}};
  }
  throw std::invalid_argument("unknown key map '" + name + "' (identity, transmvsnet)");
}

ImportReport ImportStateDict(const std::string& path, torch::nn::Module& module, const KeyMap& key_map,
                             bool strict) {
  const std::vector<uint8_t> bytes = bridge::ReadFileBytes(path);
  c10::IValue value;
  try {
    value = torch::pickle_load(std::vector<char>(bytes.begin(), bytes.end()));
  } catch (const c10::Error& e) {
    bridge::ThrowInputError(path, "cannot unpickle (save a plain dict with torch.save and the zip format): " +
                                      std::string(e.what_without_backtrace()));
  }
  if (!value.isGenericDict()) bridge::ThrowInputError(path, "not a dict of tensors");
  std::map<std::string, torch::Tensor> source;
  for (const auto& item : value.toGenericDict()) {
    if (!item.key().isString() || !item.value().isTensor()) continue;  // metadata entries
    std::string key = item.key().toStringRef();
    if (key.rfind("module.", 0) == 0) key = key.substr(7);
    for (const auto& [from, to] : key_map) {
      if (key.rfind(from, 0) == 0) {
        key = to + key.substr(from.size());
        break;
      }
    }
    source[key] = item.value().toTensor();
  }
  ImportReport report;
  torch::NoGradGuard no_grad;
  std::map<std::string, bool> used;
  auto copy = [&](const std::string& name, torch::Tensor& target) {
    const auto it = source.find(name);
    if (it == source.end()) {
      report.missing.push_back(name);
      return;
    }
    used[name] = true;
    if (it->second.sizes() != target.sizes()) {
      std::ostringstream s;
      s << name << ": " << it->second.sizes() << " vs " << target.sizes();
      report.mismatched.push_back(s.str());
      return;
    }
    target.copy_(it->second.to(target.device(), target.scalar_type()));
    report.loaded.push_back(name);
  };
  for (auto& p : module.named_parameters(true)) copy(p.key(), p.value());
  for (auto& b : module.named_buffers(true)) copy(b.key(), b.value());
  for (const auto& [key, tensor] : source) {
    if (!used.count(key)) report.unexpected.push_back(key);
  }
  if (strict && (!report.missing.empty() || !report.unexpected.empty() || !report.mismatched.empty())) {
    const std::string first = !report.mismatched.empty() ? "shape " + report.mismatched[0]
                              : !report.missing.empty()  ? "missing " + report.missing[0]
                                                         : "unexpected " + report.unexpected[0];
    bridge::ThrowInputError(path, bridge::Str(report.missing.size(), " missing, ", report.unexpected.size(),
                                              " unexpected, ", report.mismatched.size(), " mis-shaped keys (first: ",
                                              first, ")"));
  }
  return report;
}

}  // namespace wtmvs::model
