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
  for (double w : stage_weights) bridge::CheckOption(w >= 0, "adaptation stage weights must be >= 0");
}

}  // namespace wtmvs::model
