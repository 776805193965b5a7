#include <glog/logging.h>

#include "plugin/command_util.h"
#include "plugin/commands.h"
#include "plugin/option_manager.h"

namespace wtmvs::plugin {

void RunSynthImpl(const std::string& workspace_path, const synth::SynthOptions& options) {
  synth::SynthesizeWorkspace(workspace_path, options);
}

int RunSynth(int argc, char** argv) {
  std::string workspace_path;
  synth::SynthOptions options;
  int seed = 0;
  OptionManager manager("synth");
  manager.AddRequiredOption("workspace_path", &workspace_path, "Output workspace folder.");
  manager.AddDefaultOption("Synth.seed", &seed, "Random seed of the scene and the noise.");
  manager.AddDefaultOption("Synth.num_images", &options.num_images, "Number of views.");
  manager.AddDefaultOption("Synth.width", &options.width, "Image width in pixels.");
  manager.AddDefaultOption("Synth.height", &options.height, "Image height in pixels.");
  manager.AddDefaultOption("Synth.focal_factor", &options.focal_factor,
                           "Focal length in units of the image width.");
  manager.AddDefaultOption("Synth.radius", &options.radius, "Camera distance to the scene centre.");
  manager.AddDefaultOption("Synth.elevation_deg", &options.elevation_deg, "Camera elevation.");
  manager.AddDefaultOption("Synth.arc_deg", &options.arc_deg, "Angular span of the camera arc.");
  manager.AddDefaultOption("Synth.num_points", &options.num_points,
                           "Surface samples tried for sparse points.");
  manager.AddDefaultOption("Synth.noise_sigma", &options.noise_sigma, "Sensor noise (0-1 units).");
  manager.AddDefaultOption("Synth.write_gt_as_stereo", &options.write_gt_as_stereo,
                           "Also write the GT maps as stereo/*/NAME.geometric.bin.");
  return RunGuarded([&] {
    if (!manager.Parse(argc, argv)) return;
    if (seed < 0) throw std::invalid_argument("Synth.seed must be >= 0");
    options.seed = static_cast<uint32_t>(seed);
    RunSynthImpl(workspace_path, options);
  });
}

}  // namespace wtmvs::plugin
