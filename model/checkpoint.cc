#include "model/checkpoint.h"

#include <cstring>

#include "colmap_bridge/errors.h"
#include "colmap_bridge/file_utils.h"

namespace wtmvs::model {

namespace {

constexpr char kFormat[] = "colmap-wtmvs-checkpoint-1";

torch::Tensor StringTensor(const std::string& s) {
  torch::Tensor t = torch::empty({static_cast<int64_t>(s.size())}, torch::kUInt8);
  std::memcpy(t.data_ptr<uint8_t>(), s.data(), s.size());
  return t;
}

std::string TensorString(const torch::Tensor& t) {
  const torch::Tensor c = t.contiguous().to(torch::kUInt8);
  return std::string(reinterpret_cast<const char*>(c.data_ptr<uint8_t>()), c.numel());
}

c10::Dict<std::string, torch::Tensor> ReadDict(const std::string& path) {
  const std::vector<uint8_t> bytes = bridge::ReadFileBytes(path);
  c10::IValue value;
  try {
    value = torch::pickle_load(std::vector<char>(bytes.begin(), bytes.end()));
  } catch (const c10::Error& e) {
    bridge::ThrowInputError(path, "not a torch pickle file (" + std::string(e.what_without_backtrace()) + ")");
  }
  if (!value.isGenericDict()) bridge::ThrowInputError(path, "checkpoint is not a dictionary");
  c10::Dict<std::string, torch::Tensor> dict;
  for (const auto& item : value.toGenericDict()) {
    if (!item.key().isString() || !item.value().isTensor()) {
      bridge::ThrowInputError(path, "checkpoint entries must be string -> tensor");
    }
    dict.insert(item.key().toStringRef(), item.value().toTensor());
  }
  if (!dict.contains("meta.format") || TensorString(dict.at("meta.format")) != kFormat) {
    bridge::ThrowInputError(path, std::string("not a colmap-wtmvs checkpoint (no meta.format = ") + kFormat + ")");
  }
  return dict;
}

CheckpointInfo Info(const c10::Dict<std::string, torch::Tensor>& dict, const std::string& path) {
  CheckpointInfo info;
  try {
    info.options = WtMvsNetOptions::Deserialize(TensorString(dict.at("meta.options")));
  } catch (const std::exception& e) {
    bridge::ThrowInputError(path, std::string("invalid network options: ") + e.what());
  }
  if (dict.contains("state.epoch")) info.state.epoch = dict.at("state.epoch").item<int64_t>();
  if (dict.contains("state.step")) info.state.step = dict.at("state.step").item<int64_t>();
  return info;
}

}  // namespace

void SaveCheckpoint(const std::string& path, torch::nn::Module& module, const WtMvsNetOptions& options,
                    const TrainingState& state, bool half_precision) {
  c10::Dict<std::string, torch::Tensor> dict;
  dict.insert("meta.format", StringTensor(kFormat));
  dict.insert("meta.options", StringTensor(options.Serialize()));
  dict.insert("state.epoch", torch::tensor(state.epoch, torch::kInt64));
  dict.insert("state.step", torch::tensor(state.step, torch::kInt64));
  auto add = [&](const std::string& name, const torch::Tensor& t) {
    torch::Tensor c = t.detach().to(torch::kCPU).contiguous();
    if (half_precision && c.is_floating_point()) c = c.to(torch::kFloat16);
    dict.insert("model." + name, c);
  };
  for (const auto& p : module.named_parameters(true)) add(p.key(), p.value());
  for (const auto& b : module.named_buffers(true)) add(b.key(), b.value());
  const std::vector<char> bytes = torch::pickle_save(c10::IValue(dict));
  bridge::WriteFileAtomically(path, [&](std::ostream& out) {
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  });
}

CheckpointInfo ReadCheckpointInfo(const std::string& path) { return Info(ReadDict(path), path); }

namespace {

// File shape equals the target's but for a smaller dimension 1.
bool GrowsAlongInputChannels(const torch::Tensor& value, const torch::Tensor& target) {
  if (value.dim() != target.dim() || value.dim() < 2 || value.size(1) >= target.size(1)) return false;
  for (int64_t d = 0; d < value.dim(); ++d) {
    if (d != 1 && value.size(d) != target.size(d)) return false;
  }
  return true;
}

}  // namespace

CheckpointInfo LoadCheckpoint(const std::string& path, torch::nn::Module& module, bool grow_input_channels) {
  const c10::Dict<std::string, torch::Tensor> dict = ReadDict(path);
  const CheckpointInfo info = Info(dict, path);
  torch::NoGradGuard no_grad;
  size_t used = 0;
  auto load = [&](const std::string& name, torch::Tensor& target) {
    const std::string key = "model." + name;
    if (!dict.contains(key)) bridge::ThrowInputError(path, "missing weight '" + key + "'");
    const torch::Tensor value = dict.at(key);
    if (grow_input_channels && GrowsAlongInputChannels(value, target)) {
      target.zero_();
      target.slice(1, 0, value.size(1)).copy_(value.to(target.device(), target.scalar_type()));
      ++used;
      return;
    }
    if (value.sizes() != target.sizes()) {
      bridge::ThrowInputError(path, bridge::Str("weight '", key, "' has shape ", value.sizes(), ", the network needs ",
                                                target.sizes()));
    }
    target.copy_(value.to(target.device(), target.scalar_type()));
    ++used;
  };
  for (auto& p : module.named_parameters(true)) load(p.key(), p.value());
  for (auto& b : module.named_buffers(true)) load(b.key(), b.value());
  size_t weights = 0;
  for (const auto& item : dict) weights += item.key().rfind("model.", 0) == 0;
  if (weights != used) {
    bridge::ThrowInputError(path, bridge::Str(weights - used, " weights in the file are not used by the network"));
  }
  return info;
}

}  // namespace wtmvs::model
