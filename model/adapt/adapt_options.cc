#include "model/adapt/adapt_options.h"

#include "colmap_bridge/errors.h"

namespace wtmvs::model {

using bridge::Str;

void AdaptOptions::Check() const {
  bridge::CheckOption(num_steps >= 0, Str("WTMVS.adapt_steps must be >= 0, got ", num_steps));
  bridge::CheckOption(learning_rate > 0, Str("WTMVS.adapt_learning_rate must be > 0, got ", learning_rate));
  bridge::CheckOption(crop_height >= 32 && crop_width >= 32 && crop_height % 32 == 0 && crop_width % 32 == 0,
                      Str("WTMVS.adapt_crop_width and adapt_crop_height must be multiples of 32 (>= 32), got ", crop_width, "x", crop_height));
  bridge::CheckOption(num_views >= 2, Str("WTMVS.adapt_num_views must be >= 2, got ", num_views));
  bridge::CheckOption(smoothness_weight >= 0, "WTMVS.adapt_smoothness_weight must be >= 0");
  bridge::CheckOption(photometric_weight >= 0, Str("WTMVS.adapt_photometric_weight must be >= 0, got ", photometric_weight));
  bridge::CheckOption(pseudo_label_rounds >= 0,
                      Str("WTMVS.adapt_pseudo_label_rounds must be >= 0, got ", pseudo_label_rounds));
  bridge::CheckOption(pseudo_label_weight >= 0, Str("WTMVS.adapt_pseudo_label_weight must be >= 0, got ", pseudo_label_weight));
  bridge::CheckOption(photometric_weight > 0 || (pseudo_label_rounds > 0 && pseudo_label_weight > 0),
                      "WTMVS.adapt_photometric_weight 0 needs adapt_pseudo_label_rounds and adapt_pseudo_label_weight > 0 "
                      "(nothing to learn from)");
  for (double w : stage_weights) bridge::CheckOption(w >= 0, "adaptation stage weights must be >= 0");
}

}  // namespace wtmvs::model
