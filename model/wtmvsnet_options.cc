#include "model/wtmvsnet_options.h"

#include <map>
#include <sstream>
#include <stdexcept>

#include "colmap_bridge/errors.h"

namespace wtmvs::model {

namespace {

template <typename T>
std::string Join(const T& values) {
  std::ostringstream s;
  s.precision(17);
  for (size_t i = 0; i < values.size(); ++i) s << (i ? "," : "") << values[i];
  return s.str();
}

std::vector<double> SplitNumbers(const std::string& text) {
  std::vector<double> out;
  std::stringstream s(text);
  std::string item;
  while (std::getline(s, item, ',')) {
    size_t used = 0;
    const double v = std::stod(item, &used);
    bridge::CheckOption(used == item.size(), "invalid number '" + item + "'");
    out.push_back(v);
  }
  return out;
}

}  // namespace

Regularizer ParseRegularizer(const std::string& name) {
  if (name == "ct") return Regularizer::kCostTransformer;
  if (name == "cnn3d") return Regularizer::kCnn3d;
  throw std::invalid_argument("unknown regularizer '" + name + "' (ct, cnn3d)");
}

DepthSampling ParseDepthSampling(const std::string& name) {
  if (name == "linear") return DepthSampling::kLinear;
  if (name == "inverse") return DepthSampling::kInverse;
  throw std::invalid_argument("unknown depth sampling '" + name + "' (linear, inverse)");
}

const char* RegularizerName(Regularizer r) {
  return r == Regularizer::kCostTransformer ? "ct" : "cnn3d";
}

const char* DepthSamplingName(DepthSampling s) {
  return s == DepthSampling::kLinear ? "linear" : "inverse";
}

void WtMvsNetOptions::Check() const {
  bridge::CheckOption(fpn_base_channels >= 1, "fpn_base_channels must be >= 1");
  bridge::CheckOption(num_depths.size() == 3, "num_depths must have 3 entries (one per stage)");
  bridge::CheckOption(interval_ratios.size() == num_depths.size(), "interval_ratios must have one entry per stage");
  for (int d : num_depths) bridge::CheckOption(d >= 2, "every num_depths entry must be >= 2");
  for (double r : interval_ratios) bridge::CheckOption(r > 0, "every interval_ratios entry must be > 0");
  bridge::CheckOption(num_base_planes >= 2, "num_base_planes must be >= 2");
  bridge::CheckOption(wet_num_blocks >= 1 && wet_window >= 2, "wet_num_blocks must be >= 1 and wet_window >= 2");
  bridge::CheckOption(wet_num_heads >= 1 && StageChannels(0) % wet_num_heads == 0,
          "wet_num_heads must divide the 1/4 feature channels (4 * fpn_base_channels)");
  bridge::CheckOption(wet_mlp_ratio > 0 && ct_mlp_ratio > 0, "mlp ratios must be > 0");
  bridge::CheckOption(num_groups >= 1, "num_groups must be >= 1");
  bridge::CheckOption(ncc_window == 0 || (ncc_window >= 3 && ncc_window % 2 == 1),
                      "ncc_window must be 0 (off) or odd and >= 3");
  for (int s = 0; s < 3; ++s) {
    bridge::CheckOption(StageChannels(s) % num_groups == 0,
            "num_groups must divide the feature channels of every stage (fpn_base_channels)");
  }
  bridge::CheckOption(ct_embed_dim >= 1 && ct_num_heads >= 1 && ct_embed_dim % ct_num_heads == 0,
          "ct_num_heads must divide ct_embed_dim");
  for (int w : ct_window) bridge::CheckOption(w >= 1, "ct_window entries must be >= 1");
  bridge::CheckOption(ct_num_blocks >= 1, "ct_num_blocks must be >= 1");
  bridge::CheckOption(cnn3d_base_channels >= 1, "cnn3d_base_channels must be >= 1");
  bridge::CheckOption(attention_chunk >= 0, "attention_chunk must be >= 0");
}

WtMvsNetOptions WtMvsNetOptions::Paper() { return WtMvsNetOptions(); }

WtMvsNetOptions WtMvsNetOptions::Tiny() {
  WtMvsNetOptions o;
  o.fpn_base_channels = 4;  // 16 / 8 / 4 channels
  o.num_depths = {8, 4, 2};
  o.interval_ratios = {4.0, 2.0, 1.0};
  o.num_base_planes = 32;
  o.wet_window = 8;
  o.wet_num_heads = 2;
  o.wet_mlp_ratio = 2.0;
  o.num_groups = 4;
  o.ct_embed_dim = 8;
  o.ct_window = {2, 4, 4};
  o.ct_num_blocks = 2;
  o.ct_num_heads = 1;
  o.ct_mlp_ratio = 2.0;
  o.cnn3d_base_channels = 4;
  return o;
}

WtMvsNetOptions WtMvsNetOptions::Preset(const std::string& name) {
  if (name == "paper") return Paper();
  if (name == "tiny") return Tiny();
  throw std::invalid_argument("unknown network preset '" + name + "' (paper, tiny)");
}

std::string WtMvsNetOptions::Serialize() const {
  std::ostringstream s;
  s.precision(17);
  s << "fpn_base_channels=" << fpn_base_channels << "\n"
    << "num_depths=" << Join(num_depths) << "\n"
    << "interval_ratios=" << Join(interval_ratios) << "\n"
    << "num_base_planes=" << num_base_planes << "\n"
    << "stage1_sampling=" << DepthSamplingName(stage1_sampling) << "\n"
    << "use_wet=" << use_wet << "\n"
    << "wet_num_blocks=" << wet_num_blocks << "\n"
    << "wet_window=" << wet_window << "\n"
    << "wet_num_heads=" << wet_num_heads << "\n"
    << "wet_mlp_ratio=" << wet_mlp_ratio << "\n"
    << "wet_pathway=" << wet_pathway << "\n"
    << "num_groups=" << num_groups << "\n"
    << "use_view_weights=" << use_view_weights << "\n"
    << "ncc_window=" << ncc_window << "\n"
    << "regularizer=" << RegularizerName(regularizer) << "\n"
    << "ct_embed_dim=" << ct_embed_dim << "\n"
    << "ct_window=" << Join(ct_window) << "\n"
    << "ct_num_blocks=" << ct_num_blocks << "\n"
    << "ct_num_heads=" << ct_num_heads << "\n"
    << "ct_mlp_ratio=" << ct_mlp_ratio << "\n"
    << "cnn3d_base_channels=" << cnn3d_base_channels << "\n"
    << "attention_chunk=" << attention_chunk << "\n";
  return s.str();
}

WtMvsNetOptions WtMvsNetOptions::Deserialize(const std::string& text) {
  WtMvsNetOptions o;
  std::stringstream lines(text);
  std::string line;
  while (std::getline(lines, line)) {
    if (line.empty()) continue;
    const size_t eq = line.find('=');
    bridge::CheckOption(eq != std::string::npos, "invalid options line '" + line + "'");
    const std::string key = line.substr(0, eq), value = line.substr(eq + 1);
    const std::vector<double> nums =
        (key == "stage1_sampling" || key == "regularizer") ? std::vector<double>() : SplitNumbers(value);
    auto one = [&]() {
      bridge::CheckOption(nums.size() == 1, "option " + key + " needs one value");
      return nums[0];
    };
    if (key == "fpn_base_channels") o.fpn_base_channels = static_cast<int>(one());
    else if (key == "num_depths") o.num_depths.assign(nums.begin(), nums.end());
    else if (key == "interval_ratios") o.interval_ratios = nums;
    else if (key == "num_base_planes") o.num_base_planes = static_cast<int>(one());
    else if (key == "stage1_sampling") o.stage1_sampling = ParseDepthSampling(value);
    else if (key == "use_wet") o.use_wet = one() != 0;
    else if (key == "wet_num_blocks") o.wet_num_blocks = static_cast<int>(one());
    else if (key == "wet_window") o.wet_window = static_cast<int>(one());
    else if (key == "wet_num_heads") o.wet_num_heads = static_cast<int>(one());
    else if (key == "wet_mlp_ratio") o.wet_mlp_ratio = one();
    else if (key == "wet_pathway") o.wet_pathway = one() != 0;
    else if (key == "num_groups") o.num_groups = static_cast<int>(one());
    else if (key == "use_view_weights") o.use_view_weights = one() != 0;
    else if (key == "ncc_window") o.ncc_window = static_cast<int>(one());
    else if (key == "regularizer") o.regularizer = ParseRegularizer(value);
    else if (key == "ct_embed_dim") o.ct_embed_dim = static_cast<int>(one());
    else if (key == "ct_window") {
      bridge::CheckOption(nums.size() == 3, "ct_window needs 3 values");
      for (int i = 0; i < 3; ++i) o.ct_window[i] = static_cast<int>(nums[i]);
    } else if (key == "ct_num_blocks") o.ct_num_blocks = static_cast<int>(one());
    else if (key == "ct_num_heads") o.ct_num_heads = static_cast<int>(one());
    else if (key == "ct_mlp_ratio") o.ct_mlp_ratio = one();
    else if (key == "cnn3d_base_channels") o.cnn3d_base_channels = static_cast<int>(one());
    else if (key == "attention_chunk") o.attention_chunk = static_cast<int>(one());
    else throw std::invalid_argument("unknown network option '" + key + "'");
  }
  o.Check();
  return o;
}

void LossOptions::Check(int num_stages) const {
  bridge::CheckOption(ce_weight >= 0 && geo_weight >= 0, "loss weights must be >= 0");
  bridge::CheckOption(geo_gamma >= 0, "geo_gamma must be >= 0");
  bridge::CheckOption(static_cast<int>(geo_tau_pixels.size()) == num_stages &&
              static_cast<int>(geo_tau_depth.size()) == num_stages,
          "geo_tau_pixels and geo_tau_depth need one value per stage");
}

}  // namespace wtmvs::model
