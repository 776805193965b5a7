// The dense stage: for every reference image of an undistorted COLMAP
// workspace, WT-MVSNet depth with its sources -> stereo/depth_maps/NAME.photometric.bin
// (low-confidence pixels 0), normals from depth, stereo/confidence_maps/NAME.bin;
// then a multi-view geometric consistency filter over the photometric maps ->
// NAME.geometric.bin depth and normals; stereo/fusion.cfg (and patch-match.cfg
// if missing). Every file is written atomically; images whose outputs exist
// are skipped unless overwrite is set, so a killed run resumes.
#pragma once

#include <string>
#include <vector>

#include "model/dense_options.h"

namespace wtmvs::model {

struct DenseSummary {
  std::vector<std::string> processed;  // photometric maps computed in this run
  std::vector<std::string> skipped;    // outputs existed
  std::vector<std::string> filtered;   // geometric maps written
  long long fused_points = -1;         // from stereo_fusion, -1 if not run
};

DenseSummary RunDense(const DenseOptions& options);

}  // namespace wtmvs::model
