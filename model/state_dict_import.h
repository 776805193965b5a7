// Imports PyTorch state dicts (torch.save zip files of a flat dict of
// tensors, read with torch::pickle_load) into our modules, renaming keys with
// a prefix table. The "transmvsnet" table maps TransMVSNet/CasMVSNet names
// (feature.*, FMT_with_pathway.*, cost_regularization.*,
// DepthNet.pixel_wise_net.*) onto ours; keys of blocks we do not have (FMT
// layers, DCN offsets) are reported as unexpected.
//
// Export from Python with torch.save({k: v for k, v in sd.items()}, f): the
// LibTorch 1.13 unpickler rejects OrderedDict, single-entry dicts and
// nn.Parameter objects.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include <torch/torch.h>

namespace wtmvs::model {

using KeyMap = std::vector<std::pair<std::string, std::string>>;  // (from prefix, to prefix), first match wins

// "identity" (our own names; "module." is always stripped) or "transmvsnet".
KeyMap KeyMapByName(const std::string& name);

struct ImportReport {
  std::vector<std::string> loaded;       // our names
  std::vector<std::string> missing;      // ours without a source
  std::vector<std::string> unexpected;   // source keys (after mapping) we do not have
  std::vector<std::string> mismatched;   // shape differs: "name: [a] vs [b]"
};

// Reads `path` and copies every matching tensor. With strict = true any
// missing, unexpected or mismatched key is an InputError naming the file.
ImportReport ImportStateDict(const std::string& path, torch::nn::Module& module, const KeyMap& key_map,
                             bool strict);

}  // namespace wtmvs::model
