#include <glog/logging.h>

#include "colmap_bridge/errors.h"
#include "colmap_bridge/file_utils.h"
#include "model/synth/texture_pool.h"

#include "plugin/command_util.h"
#include "plugin/commands.h"
#include "plugin/option_manager.h"

namespace wtmvs::plugin {

std::string RunSynthTextureListImpl(const std::string& workspace_path, const std::string& texture_split) {
  const synth::TextureSplit split = synth::ParseTextureSplit(texture_split.empty() ? "train" : texture_split);
  std::string text = "# path\tpackage\tlicence\tsplit\tinstalled\n";
  for (const synth::PoolTexture& t : synth::TexturePoolManifest()) {
    if (split != synth::TextureSplit::kAll && t.validation != (split == synth::TextureSplit::kValidation)) continue;
    const std::string path = bridge::JoinPaths(t.dir, t.name);
    text += bridge::Str(path, "\t", t.package, "\t", t.licence, "\t", t.validation ? "val" : "train", "\t",
                        bridge::FileExists(path) ? 1 : 0, "\n");
  }
  const std::string out = bridge::JoinPaths(workspace_path, "textures.txt");
  bridge::WriteFileAtomically(out, [&](std::ostream& os) { os << text; }, /*binary=*/false);
  return out;
}

void RunSynthImpl(const std::string& workspace_path, const synth::SynthOptions& options,
                  const std::string& output_type, int num_scenes, const std::string& pair_rule) {
  const bridge::ViewSelectionRule rule = bridge::ParseViewSelectionRule(pair_rule);
  bridge::CheckOption(num_scenes >= 1, "Synth.num_scenes must be >= 1");
  bridge::CheckOption(output_type == "workspace" || output_type == "blendedmvs" || output_type == "images" ||
                          output_type == "texture_list",
                      "Synth.output_type must be workspace, blendedmvs, images or texture_list, got '" + output_type +
                          "'");
  if (output_type == "texture_list") {
    LOG(INFO) << "Texture pool listed in " << RunSynthTextureListImpl(workspace_path, options.texture_split);
    return;
  }
  for (int k = 0; k < num_scenes; ++k) {
    synth::SynthOptions scene_options = options;
    scene_options.seed = options.seed + static_cast<uint32_t>(k);
    const std::string name = bridge::Str("scene_", std::string(4 - std::min<size_t>(4, std::to_string(k).size()), '0'), k);
    const std::string dir = num_scenes == 1 ? workspace_path : bridge::JoinPaths(workspace_path, name);
    synth::SynthResult result = synth::SynthesizeScene(scene_options);
    if (output_type == "blendedmvs") {
      synth::WriteBlendedMvsScene(workspace_path, name, result, 10, rule);
    } else if (output_type == "images") {
      synth::WriteImages(dir, result);
    } else {
      synth::WriteColmapWorkspace(dir, result, scene_options);
    }
    LOG(INFO) << "Scene " << k + 1 << "/" << num_scenes << " (seed " << scene_options.seed << ", " << result.rig
              << ") written";
  }
}

int RunSynth(int argc, char** argv) {
  std::string workspace_path;
  synth::SynthOptions options;
  int seed = 0, num_scenes = 1;
  std::string output_type = "workspace";
  std::string pair_rule = "mvsnet";
  OptionManager manager("synth");
  manager.AddRequiredOption("workspace_path", &workspace_path, "Output folder.");
  manager.AddDefaultOption("Synth.output_type", &output_type,
                           "workspace (COLMAP dense workspace + GT), blendedmvs (training layout), images, or "
                           "texture_list (WORKSPACE/textures.txt: the photo-texture pool of Synth.texture_split, "
                           "default train: path, package, licence, split, installed; nothing rendered).");
  manager.AddDefaultOption("Synth.num_scenes", &num_scenes,
                           "Scenes with seeds seed, seed+1, ... (in scene_NNNN sub-folders when > 1).");
  manager.AddDefaultOption("Synth.seed", &seed, "Random seed of the scene and the noise.");
  manager.AddDefaultOption("Synth.pair_rule", &pair_rule,
                           "blendedmvs: source ranking of pair.txt, mvsnet (colmap2mvsnet's score) or colmap "
                           "(dense's default __auto__ rule).");
  manager.AddDefaultOption("Synth.scene_type", &options.scene_type,
                           "object (objects on a ground plane, cameras on an arc), walk (terrain and "
                           "buildings, cameras on a path) or clutter (recipe v1: 10-30 floating objects over a "
                           "room, terrain or buildings, random camera rig).");
  manager.AddDefaultOption("Synth.appearance", &options.appearance,
                           "basic (training recipe v0), rich (photographs, low-texture and glossy "
                           "surfaces, exposure changes, blur) or photo (recipe v1: texture-pool photographs, "
                           "shadows, random light, white balance, noise, blur, JPEG).");
  manager.AddDefaultOption("Synth.camera_rig", &options.camera_rig,
                           "Camera layout: empty (the scene kind's own), arc, walk or random (recipe v1 rigs: "
                           "orbits, sideways and forward walks, rig_min/max_spacing_deg between neighbours; it draws its own radius, "
                           "elevation and focal length, so arc_deg, radius, elevation_deg and focal_factor do not "
                           "apply).");
  manager.AddDefaultOption("Synth.rig_min_spacing_deg", &options.rig_min_spacing_deg,
                           "random rig: smallest angle between neighbouring views (log-uniform draw).");
  manager.AddDefaultOption("Synth.rig_max_spacing_deg", &options.rig_max_spacing_deg,
                           "random rig: largest angle between neighbouring views.");
  manager.AddDefaultOption("Synth.texture_split", &options.texture_split,
                           "Texture-pool half for rich/photo: train, val (held out from training) or all; "
                           "empty = rich: skimage's eight, photo: train.");
  manager.AddDefaultOption("Synth.texture_path", &options.texture_path,
                           "rich/photo: folder of texture photographs instead of the pool.");
  manager.AddDefaultOption("Synth.walk_length", &options.walk_length, "walk: camera path length.");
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
  manager.AddDefaultOption("Synth.noise_sigma", &options.noise_sigma,
                           "Sensor noise (0-1 units); photo draws its own (0.003-0.02 per scene).");
  manager.AddDefaultOption("Synth.low_texture_share", &options.low_texture_share,
                           "rich/photo: share of nearly uniform surfaces; < 0 = the appearance's own "
                           "(rich 0.15, photo 0.12).");
  manager.AddDefaultOption("Synth.write_gt_as_stereo", &options.write_gt_as_stereo,
                           "Also write the GT maps as stereo/*/NAME.geometric.bin.");
  return RunGuarded([&] {
    if (!manager.Parse(argc, argv)) return;
    if (seed < 0) throw std::invalid_argument("Synth.seed must be >= 0");
    options.seed = static_cast<uint32_t>(seed);
    RunSynthImpl(workspace_path, options, output_type, num_scenes, pair_rule);
  });
}

}  // namespace wtmvs::plugin
