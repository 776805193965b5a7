#include "model/dense_controller.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <functional>
#include <map>
#include <sstream>
#include <utility>

#include <torch/torch.h>

#include "colmap_bridge/errors.h"
#include "colmap_bridge/file_utils.h"
#include "colmap_bridge/image_io.h"
#include "colmap_bridge/mat_io.h"
#include "colmap_bridge/mvs_camera.h"
#include "colmap_bridge/workspace.h"
#include "colmap_bridge/colmap_process.h"
#include "fusion/builtin_fusion.h"
#include "fusion/consistency_filter.h"
#include "fusion/normals.h"
#include "model/adapt/scene_adaptation.h"
#include "model/checkpoint.h"
#include "model/default_weights.h"
#include "model/feature_cache.h"
#include "model/image_tensor.h"
#include "model/refine/patch_match_refinement.h"
#include "model/runtime.h"
#include "model/wtmvsnet.h"
// After the LibTorch headers: glog's LOG must win over c10's (docs/building.md).
#include <glog/logging.h>

namespace wtmvs::model {

using bridge::InputType;
using bridge::Str;

void DenseOptions::Check() const {
  bridge::CheckOption(!workspace_path.empty(), "workspace_path is required");
  bridge::CheckOption(max_image_size >= 32, "max_image_size must be >= 32");
  bridge::CheckOption(feature_cache_mb >= 0, Str("WTMVS.feature_cache_mb must be >= 0, got ", feature_cache_mb));
  bridge::CheckOption(min_confidence >= 0 && min_confidence < 1, "min_confidence must be in [0, 1)");
  CheckConfidenceRule(confidence);  // WTMVS.confidence
  CheckDepthReadout(depth_readout);  // WTMVS.depth_readout
  bridge::CheckOption(orientation == "auto" || orientation == "none",
                      "WTMVS.orientation must be auto or none, got '" + orientation + "'");
  bridge::CheckOption(num_shards >= 1 && shard_index >= 0 && shard_index < num_shards,
                      "shard_index must be in [0, num_shards)");
  bridge::CheckOption(fusion == "auto" || fusion == "colmap" || fusion == "builtin" || fusion == "none",
                      "WTMVS.fusion must be auto, colmap, builtin or none, got '" + fusion + "'");
  bridge::CheckOption(!poisson_mesh || fusion != "none", "WTMVS.poisson_mesh needs fusion (WTMVS.fusion != none)");
  stereo_fusion.Check();
  builtin_fusion.Check();
  views.Check();
  depth_range.Check();
  geometric.Check();
  bridge::CheckOption(occlusion_fill == "auto" || occlusion_fill == "1" || occlusion_fill == "0",
                      "WTMVS.occlusion_fill must be auto, 1 or 0, got '" + occlusion_fill + "'");
  occlusion_fill_options.Check();
  adapt.Check();
  refine.Check();
}

bool DenseOptions::FillsOcclusions(size_t num_sources) const {
  return num_sources > 0 && (occlusion_fill == "1" || (occlusion_fill == "auto" && num_sources == 1));
}

namespace {

// Network input size multiple: FPN stride 4 x WET window at 1/4 resolution
// keeps every block free of padding at the common sizes.
constexpr int kSizeMultiple = 32;

bool OutputsExist(const bridge::Workspace& ws, const std::string& name, InputType type) {
  return bridge::FileExists(ws.DepthMapPath(name, type)) && bridge::FileExists(ws.NormalMapPath(name, type)) &&
         (type == InputType::kGeometric || bridge::FileExists(ws.ConfidenceMapPath(name)));
}

// A geometric map must be (re)computed when it is missing or older than any
// photometric map it depends on (e.g. a source finished later by another shard).
bool GeometricStale(const bridge::Workspace& ws, const bridge::SparseModel& model, const bridge::SourceViews& problem) {
  const std::string& name = model.images.at(problem.ref_id).name;
  if (!OutputsExist(ws, name, InputType::kGeometric)) return true;
  namespace fs = std::filesystem;
  const auto built = fs::last_write_time(ws.DepthMapPath(name, InputType::kGeometric));
  std::vector<bridge::image_t> inputs = {problem.ref_id};
  inputs.insert(inputs.end(), problem.src_ids.begin(), problem.src_ids.end());
  for (bridge::image_t id : inputs) {
    const std::string path = ws.DepthMapPath(model.images.at(id).name, InputType::kPhotometric);
    if (bridge::FileExists(path) && fs::last_write_time(path) > built) return true;
  }
  return false;
}

void WriteDepthAndNormals(const bridge::Workspace& ws, const std::string& name, InputType type,
                          const bridge::Mat& depth, const bridge::MvsCamera& camera) {
  // Normals first: a depth map without its normal map would abort stereo_fusion.
  bridge::WriteMat(ws.NormalMapPath(name, type), fusion::NormalsFromDepth(depth, camera), bridge::MapKind::kNormal);
  bridge::WriteMat(ws.DepthMapPath(name, type), depth, bridge::MapKind::kDepth);
}

// What one `dense` run works on: the workspace, its cameras and this shard's
// reference images with their sources and depth ranges.
struct DenseJob {
  explicit DenseJob(const std::string& path) : ws(path), model(ws.Model()) {}
  DenseJob(const DenseJob&) = delete;  // `model` refers into `ws`
  DenseJob& operator=(const DenseJob&) = delete;
  bridge::Workspace ws;
  const bridge::SparseModel& model;
  std::map<bridge::image_t, bridge::MvsCamera> cameras;
  std::map<bridge::image_t, bridge::DepthRange> ranges;
  std::vector<bridge::SourceViews> problems;  // this shard's, in order
  std::vector<bridge::SourceViews> all_problems;  // every shard's (what adaptation learns from)

  const std::string& Name(bridge::image_t id) const { return model.images.at(id).name; }
};

// Whether this run computes the reference's photometric maps: they are
// missing, or WTMVS.overwrite.
bool PhotometricMapsDue(const DenseOptions& options, const DenseJob& job, const bridge::SourceViews& problem) {
  return options.overwrite || !OutputsExist(job.ws, job.Name(problem.ref_id), InputType::kPhotometric);
}

// Reads the model, picks sources (patch-match.cfg or the automatic rule) and
// depth ranges, keeps WTMVS.image_names and this shard's share.
void PlanDenseJob(const DenseOptions& options, DenseJob* job) {
  const bridge::Workspace& ws = job->ws;
  const bridge::SparseModel& model = job->model;
  ws.CheckImagesExist();
  ws.CreateStereoDirs();
  for (const auto& [id, image] : model.images) {
    job->cameras[id] = bridge::MakeMvsCamera(model.cameras.at(image.camera_id), image, ws.SparseDir());
  }
  std::vector<bridge::PatchMatchProblemSpec> specs;
  const bool use_cfg = options.use_patch_match_cfg && bridge::FileExists(ws.PatchMatchConfigPath());
  if (use_cfg) specs = bridge::ReadPatchMatchConfig(ws.PatchMatchConfigPath());
  std::vector<bridge::SourceViews> problems =
      bridge::SelectSourceViews(model, options.views, use_cfg ? &specs : nullptr, ws.PatchMatchConfigPath());
  job->ranges = bridge::ComputeDepthRanges(model, options.depth_range, ws.SparseDir());
  if (!options.image_names.empty()) {
    for (const auto& name : options.image_names) model.ImageIdByName(name, "WTMVS.image_names");
    problems.erase(std::remove_if(problems.begin(), problems.end(),
                                  [&](const bridge::SourceViews& p) {
                                    return std::find(options.image_names.begin(), options.image_names.end(),
                                                     job->Name(p.ref_id)) == options.image_names.end();
                                  }),
                   problems.end());
  }
  job->all_problems = problems;
  for (size_t i = 0; i < problems.size(); ++i) {
    if (static_cast<int>(i % options.num_shards) == options.shard_index) job->problems.push_back(problems[i]);
  }
}

WtMvsNet LoadNetwork(const DenseOptions& options, const torch::Device& device, size_t num_references) {
  const std::string checkpoint = ResolveCheckpoint(options.checkpoint);
  const CheckpointInfo info = ReadCheckpointInfo(checkpoint);
  WtMvsNet net(info.options);
  LoadCheckpoint(checkpoint, *net);
  net->to(device);
  net->eval();
  LOG(INFO) << DescribeRuntime() << "; network " << RegularizerName(info.options.regularizer)
            << (info.options.use_wet ? " + WET" : "") << " from " << checkpoint << "; " << num_references
            << " reference images";
  return net;
}

// The reference and its sources at the reference's network size, turned a
// quarter counter-clockwise when `turned` (then H x W below is width x height).
struct NetworkInputs {
  int width = 0, height = 0;  // the maps' size (unturned)
  bool turned = false;
  std::vector<bridge::image_t> ids;  // the V views: the reference, then its sources
  torch::Tensor images;  // [1, V, 3, H, W]
  torch::Tensor K;       // [1, V, 3, 3], scaled per axis
  torch::Tensor E;       // [1, V, 4, 4]
  bridge::RgbImage reference_image;  // full size; read only for previews
};

// WTMVS.orientation: whether this reference goes through the network turned.
bool TurnForNetwork(const DenseOptions& options, const DenseJob& job, const bridge::SourceViews& problem) {
  if (options.orientation != "auto") return false;
  std::vector<const bridge::MvsCamera*> sources;
  for (bridge::image_t id : problem.src_ids) sources.push_back(&job.cameras.at(id));
  return bridge::BaselinesMostlyVertical(job.cameras.at(problem.ref_id), sources);
}

// A network output map [B, H, W] of turned inputs back to the image's orientation.
torch::Tensor TurnBack(const torch::Tensor& map, bool turned) {
  return turned ? torch::rot90(map, -1, {1, 2}).contiguous() : map;
}

NetworkInputs ReadNetworkInputs(const DenseJob& job, const bridge::SourceViews& problem, int max_image_size,
                                bool keep_reference_image, bool turned) {
  NetworkInputs in;
  in.turned = turned;
  bridge::NetworkSizeOptions size_options;
  size_options.max_image_size = max_image_size;
  size_options.size_multiple = kSizeMultiple;
  const bridge::MvsCamera& ref_camera = job.cameras.at(problem.ref_id);
  bridge::ComputeNetworkSize(ref_camera.width, ref_camera.height, size_options, &in.width, &in.height);
  in.ids = {problem.ref_id};
  in.ids.insert(in.ids.end(), problem.src_ids.begin(), problem.src_ids.end());
  std::vector<torch::Tensor> images, Ks, Es;
  for (bridge::image_t id : in.ids) {
    const std::string path = job.ws.ImagePath(job.Name(id));
    bridge::RgbImage image = bridge::ReadRgbImage(path);
    const bridge::MvsCamera& camera = job.cameras.at(id);
    if (image.width != camera.width || image.height != camera.height) {
      bridge::ThrowInputError(path, Str("image is ", image.width, "x", image.height, " but its camera is ",
                                        camera.width, "x", camera.height));
    }
    if (keep_reference_image && id == problem.ref_id) in.reference_image = image;
    const torch::Tensor rgb = ImageToTensor(bridge::ResizeRgbImage(image, in.width, in.height));  // [3, H, W]
    images.push_back(turned ? torch::rot90(rgb, 1, {1, 2}).contiguous() : rgb);
    const bridge::MvsCamera rescaled = camera.Rescaled(in.width, in.height);
    const bridge::MvsCamera scaled = turned ? rescaled.QuarterTurned() : rescaled;
    Ks.push_back(IntrinsicsTensor(scaled));
    Es.push_back(ExtrinsicsTensor(scaled));
  }
  in.images = torch::stack(images).unsqueeze(0);
  in.K = torch::stack(Ks).unsqueeze(0);
  in.E = torch::stack(Es).unsqueeze(0);
  return in;
}

// The network's maps of one reference at its network size, in the image's
// orientation: depth (0 below WTMVS.min_confidence), the depth before that
// threshold, and confidence.
struct PredictedMaps {
  NetworkInputs in;
  bridge::Mat depth, network_depth, confidence;
};

// The key of a view's FPN features in a FeatureCache: the image at the
// network size of the reference it goes through with, and its orientation.
std::string FeatureKey(bridge::image_t id, const NetworkInputs& in) {
  return Str(id, " ", in.width, "x", in.height, in.turned ? " turned" : "");
}

// `cache` (may be null): the views' FPN features are taken from it where
// there, and the others kept in it.
PredictedMaps PredictMaps(const DenseOptions& options, const DenseJob& job, const bridge::SourceViews& problem,
                          const torch::Device& device, WtMvsNet& net, bool keep_reference_image,
                          FeatureCache* cache) {
  PredictedMaps maps;
  maps.in = ReadNetworkInputs(job, problem, options.max_image_size, keep_reference_image,
                              TurnForNetwork(options, job, problem));
  const NetworkInputs& in = maps.in;
  const bridge::DepthRange& range = job.ranges.at(problem.ref_id);
  std::vector<ViewFeatures> features(in.ids.size());
  std::vector<bool> computed(in.ids.size(), true);  // not from the cache
  if (cache != nullptr) {
    for (size_t v = 0; v < in.ids.size(); ++v) {
      features[v] = cache->Find(FeatureKey(in.ids[v], in));
      computed[v] = features[v].empty();
    }
  }
  WtMvsNetOutput out;
  {
    torch::NoGradGuard no_grad;
    out = net->forward(in.images.to(device), in.K.to(device), in.E.to(device),
                       torch::tensor({static_cast<float>(range.min)}).to(device),
                       torch::tensor({static_cast<float>(range.max)}).to(device), cache ? &features : nullptr);
  }
  if (cache != nullptr) {
    for (size_t v = 0; v < in.ids.size(); ++v) {
      if (computed[v]) cache->Insert(FeatureKey(in.ids[v], in), std::move(features[v]));
    }
  }
  maps.confidence = TensorToMap(TurnBack(ConfidenceMap(out, options.confidence), in.turned)[0]);
  maps.network_depth = TensorToMap(TurnBack(DepthMap(out, options.depth_readout), in.turned)[0]);
  maps.depth = maps.network_depth;
  for (size_t k = 0; k < maps.depth.data.size(); ++k) {
    if (maps.confidence.data[k] < options.min_confidence) maps.depth.data[k] = 0;
  }
  return maps;
}

// The network size of one reference and whether it was turned.
struct NetworkSize {
  int width = 0, height = 0;
  bool turned = false;
};

// One view of the workspace as grey at the maps' size, for the refinement.
GreyView ReadGreyView(const DenseJob& job, bridge::image_t id, int width, int height) {
  const bridge::RgbImage image = bridge::ResizeRgbImage(bridge::ReadRgbImage(job.ws.ImagePath(job.Name(id))), width, height);
  GreyView view;
  view.width = width;
  view.height = height;
  view.grey = GreyFromPlanarRgb(image.data, width, height);
  view.camera = job.cameras.at(id).Rescaled(width, height);
  return view;
}

// The refined depth where the refinement matched (depth > 0) into *depth,
// and where it did not but moved the start onto a segment plane, that depth
// (only where *depth has one: the move never gives a pixel depth); returns
// how many pixels matched.
size_t TakeMatchedPixels(const RefinedDepth& refined, bridge::Mat* depth) {
  size_t matched = 0;
  const bool moved = !refined.unmatched_on_plane.data.empty();
  for (size_t k = 0; k < depth->data.size(); ++k) {
    if (refined.depth.data[k] > 0) {
      depth->data[k] = refined.depth.data[k];
      ++matched;
    } else if (moved && refined.unmatched_on_plane.data[k] > 0 && depth->data[k] > 0) {
      depth->data[k] = refined.unmatched_on_plane.data[k];
    }
  }
  return matched;
}

// The refinement (model/refine/patch_match_refinement.h) of `start` (the
// reference's size) against the grey images of `source_ids` (and their depth
// maps, `source_depths`: one per source, or none); the pixels it matches take
// its depth in *depth, and a log line "<image>: <what> matched ..." says how
// many and how long it took.
void RefineReference(const char* what, const DenseJob& job, bridge::image_t ref_id,
                     const std::vector<bridge::image_t>& source_ids, const bridge::Mat& start,
                     const bridge::Mat& confidence, const RefineOptions& refine,
                     const std::vector<fusion::DepthView>& source_depths, bridge::Mat* depth) {
  const auto begin = std::chrono::steady_clock::now();
  const int width = depth->width, height = depth->height;
  const GreyView reference = ReadGreyView(job, ref_id, width, height);
  std::vector<GreyView> sources;
  for (bridge::image_t id : source_ids) sources.push_back(ReadGreyView(job, id, width, height));
  const bridge::DepthRange& range = job.ranges.at(ref_id);
  const RefinedDepth refined =
      RefineDepthMap(reference, sources, start, confidence, range.min, range.max, refine, source_depths);
  const size_t matched = TakeMatchedPixels(refined, depth);
  LOG(INFO) << job.Name(ref_id) << ": " << what << " matched " << 100.0 * matched / depth->data.size()
            << " % of the pixels in " << std::chrono::duration<double>(std::chrono::steady_clock::now() - begin).count()
            << " s";
}

// The first `max_sources` of a reference's sources (all when 0): those a
// refinement matches it against (WTMVS.refine_max_sources,
// WTMVS.refine_geometric_max_sources).
std::vector<bridge::image_t> FirstSources(const bridge::SourceViews& problem, int max_sources) {
  std::vector<bridge::image_t> ids = problem.src_ids;
  if (max_sources > 0 && ids.size() > static_cast<size_t>(max_sources)) ids.resize(max_sources);
  return ids;
}

// WTMVS.refine_iterations > 0: the network's depth (before the confidence
// threshold) refined against the sources (model/refine/patch_match_refinement.h);
// pixels the refinement matches take its depth, the others keep the network's.
void RefineAgainstSources(const DenseOptions& options, const DenseJob& job, const bridge::SourceViews& problem,
                          PredictedMaps* maps) {
  RefineOptions refine = options.refine;
  refine.seed = options.refine.seed + problem.ref_id;
  const bool from_network = refine.init == "network";
  const int width = maps->depth.width, height = maps->depth.height;
  const bridge::Mat start = from_network ? maps->network_depth : bridge::Mat(width, height, 1, 0.f);  // 0: random
  RefineReference("refinement", job, problem.ref_id, FirstSources(problem, options.refine.max_sources), start,
                  from_network ? maps->confidence : bridge::Mat(), refine, {}, &maps->depth);
}

// One reference: network, confidence threshold, refinement, maps (and preview) written.
NetworkSize ComputePhotometricMaps(const DenseOptions& options, const DenseJob& job, const bridge::SourceViews& problem,
                                   const torch::Device& device, WtMvsNet& net, FeatureCache* cache) {
  const std::string& name = job.Name(problem.ref_id);
  PredictedMaps maps = PredictMaps(options, job, problem, device, net, options.write_previews, cache);
  if (options.refine.enabled()) RefineAgainstSources(options, job, problem, &maps);
  const NetworkInputs& in = maps.in;
  const bridge::Workspace& ws = job.ws;
  bridge::WriteMat(ws.ConfidenceMapPath(name), maps.confidence, bridge::MapKind::kConfidence);
  WriteDepthAndNormals(ws, name, InputType::kPhotometric, maps.depth,
                       job.cameras.at(problem.ref_id).Rescaled(in.width, in.height));
  if (options.write_previews) {
    const std::string dir = bridge::JoinPaths(ws.StereoDir(), "previews");
    bridge::CreateDirs(dir);
    bridge::WriteDepthPreviewPanel(bridge::JoinPaths(dir, name + ".png"), in.reference_image, maps.depth,
                                   maps.confidence);
  }
  return {in.width, in.height, in.turned};
}

// The reference's depth (from `load`) as views[0] and its sources' (those
// `load` finds) as views[neighbours[k]], with their cameras at the maps'
// sizes; no views when the reference has no depth.
using DepthLoader = std::function<const bridge::Mat*(bridge::image_t)>;
struct ReferenceDepthViews {
  std::vector<fusion::DepthView> views;
  std::vector<size_t> neighbours;
};
ReferenceDepthViews LoadReferenceDepthViews(const DenseJob& job, const bridge::SourceViews& problem,
                                            const DepthLoader& load) {
  ReferenceDepthViews out;
  const bridge::Mat* ref_depth = load(problem.ref_id);
  if (ref_depth == nullptr) return out;
  out.views.push_back({ref_depth, job.cameras.at(problem.ref_id).Rescaled(ref_depth->width, ref_depth->height)});
  for (bridge::image_t id : problem.src_ids) {
    if (const bridge::Mat* d = load(id)) {
      out.views.push_back({d, job.cameras.at(id).Rescaled(d->width, d->height)});
      out.neighbours.push_back(out.views.size() - 1);
    }
  }
  return out;
}

// The reference's depth filtered for agreement with its sources'; an empty
// Mat when the reference has none.
bridge::Mat FilterAgainstSources(const DenseOptions& options, const ReferenceDepthViews& depths) {
  if (depths.views.empty()) return bridge::Mat();
  fusion::ConsistencyFilterOptions geometric = options.geometric;
  geometric.min_num_consistent =
      std::min<int>(geometric.min_num_consistent, std::max<size_t>(1, depths.neighbours.size()));
  return fusion::FilterDepthMap(0, depths.views, depths.neighbours, geometric);
}

bridge::Mat FilterAgainstSources(const DenseOptions& options, const DenseJob& job, const bridge::SourceViews& problem,
                                 const DepthLoader& load) {
  return FilterAgainstSources(options, LoadReferenceDepthViews(job, problem, load));
}

// Self-training labels (WTMVS.adapt_pseudo_label_rounds): every reference's
// depth with the network as it is now, kept where the geometric filter finds
// agreement with its sources; at the network size, in the image's orientation.
std::map<bridge::image_t, bridge::Mat> ComputePseudoLabels(const DenseOptions& options, const DenseJob& job,
                                                           const torch::Device& device, WtMvsNet& net) {
  const auto start = std::chrono::steady_clock::now();
  std::map<bridge::image_t, bridge::Mat> depths;
  for (const bridge::SourceViews& problem : job.all_problems) {
    depths[problem.ref_id] = PredictMaps(options, job, problem, device, net, false, nullptr).depth;
  }
  const DepthLoader load = [&](bridge::image_t id) -> const bridge::Mat* {
    const auto it = depths.find(id);
    return it == depths.end() ? nullptr : &it->second;
  };
  std::map<bridge::image_t, bridge::Mat> labels;
  size_t labelled = 0, pixels = 0;
  for (const bridge::SourceViews& problem : job.all_problems) {
    bridge::Mat& label = labels[problem.ref_id] = FilterAgainstSources(options, job, problem, load);
    labelled += static_cast<size_t>(std::count_if(label.data.begin(), label.data.end(), [](float d) { return d > 0; }));
    pixels += label.data.size();
  }
  LOG(INFO) << "Pseudo-labels: " << labelled << " of " << pixels << " pixels ("
            << 100.0 * labelled / std::max<size_t>(1, pixels) << " %) of " << labels.size() << " references, "
            << std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() << " s";
  return labels;
}

// What adapted weights depend on, one "name value" per line: the base
// checkpoint's bytes, every option of the adaptation and of the network
// inputs, and the views it learns from. Weights saved under another key are
// stale.
std::string AdaptedWeightsKey(const DenseOptions& options, const DenseJob& job) {
  const std::string checkpoint = ResolveCheckpoint(options.checkpoint);
  const AdaptOptions& a = options.adapt;
  std::ostringstream key;
  key.precision(17);
  key << "format colmap-wtmvs-adapted-1\n"
      << "base_checkpoint " << checkpoint << "\n"
      << "base_checkpoint_fnv1a " << std::hex << bridge::HashFileContents(checkpoint) << std::dec << "\n"
      << "adapt_steps " << a.num_steps << "\nadapt_learning_rate " << a.learning_rate << "\nadapt_crop "
      << a.crop_width << "x" << a.crop_height << "\nadapt_num_views " << a.num_views << "\nadapt_stage_weights";
  for (const double w : a.stage_weights) key << " " << w;
  key << "\nadapt_smoothness_weight " << a.smoothness_weight << "\nadapt_photometric_weight " << a.photometric_weight
      << "\nadapt_pseudo_label_rounds " << a.pseudo_label_rounds;
  if (a.pseudo_label_rounds > 0) {  // what the labels depend on
    key << "\nadapt_pseudo_label_weight " << a.pseudo_label_weight << "\nconfidence " << options.confidence
        << "\nmin_confidence " << options.min_confidence << "\ndepth_readout " << options.depth_readout
        << "\nfilter " << options.geometric.max_reproj_error << " " << options.geometric.max_relative_depth_error
        << " " << options.geometric.min_num_consistent;
    if (options.geometric.min_triangulation_angle_deg > 0) key << " " << options.geometric.min_triangulation_angle_deg;
  }
  key << "\nadapt_seed " << a.seed
      << "\nmax_image_size " << options.max_image_size << "\norientation " << options.orientation
      << "\nprecision " << MatmulPrecisionName(GetMatmulPrecision()) << "\nviews";
  for (const bridge::SourceViews& problem : job.all_problems) {
    key << " " << problem.ref_id << ":";
    for (const bridge::image_t id : problem.src_ids) key << id << ",";
  }
  key << "\n";
  return key.str();
}

// WTMVS.adapt_steps > 0: the network adapted to this workspace's images
// (model/adapt/scene_adaptation.h), or the weights an earlier run adapted
// (stereo/wtmvs_adapted.ckpt; every shard uses the same file) when its key
// (stereo/wtmvs_adapted.ckpt.key, AdaptedWeightsKey) matches and not
// `overwrite`. Nothing happens when no photometric map is to be computed.
void AdaptNetworkToWorkspace(const DenseOptions& options, const DenseJob& job, const torch::Device& device,
                             WtMvsNet& net) {
  if (!options.adapt.enabled() || job.all_problems.empty()) return;
  if (std::none_of(job.problems.begin(), job.problems.end(),
                   [&](const bridge::SourceViews& p) { return PhotometricMapsDue(options, job, p); })) {
    return;
  }
  const std::string path = bridge::JoinPaths(job.ws.StereoDir(), "wtmvs_adapted.ckpt");
  const std::string key_path = path + ".key";
  const std::string key = AdaptedWeightsKey(options, job);
  if (!options.overwrite && bridge::FileExists(path) && bridge::FileExists(key_path)) {
    const std::vector<uint8_t> saved = bridge::ReadFileBytes(key_path, 1 << 24);
    if (std::string(saved.begin(), saved.end()) == key) {
      LoadCheckpoint(path, *net);
      LOG(INFO) << "Adapted weights from " << path;
      return;
    }
    LOG(INFO) << path << " was adapted from another checkpoint, options or views (" << key_path
              << "); adapting again";
  }
  // The key goes first and comes back last: a run cut off in between leaves no key, so no stale weights.
  std::filesystem::remove(key_path);
  std::map<bridge::image_t, bridge::Mat> labels;  // self-training's, empty for the photometric loss alone
  const AdaptSampleLoader load = [&](size_t index) {
    const bridge::SourceViews& problem = job.all_problems.at(index);
    // Only the views a step uses are read; the turn is decided on all sources, as for the maps.
    bridge::SourceViews used = problem;
    used.src_ids.resize(std::min(used.src_ids.size(), static_cast<size_t>(options.adapt.num_views - 1)));
    const bool turned = TurnForNetwork(options, job, problem);
    const NetworkInputs in = ReadNetworkInputs(job, used, options.max_image_size, false, turned);
    const bridge::DepthRange& range = job.ranges.at(problem.ref_id);
    AdaptSample sample{in.images, in.K, in.E, static_cast<float>(range.min), static_cast<float>(range.max)};
    const auto label = labels.find(problem.ref_id);
    if (label != labels.end() && !label->second.data.empty()) {
      const torch::Tensor depth = MapToTensor(label->second);  // [H, W], the image's orientation
      sample.labels = (turned ? torch::rot90(depth, 1, {0, 1}) : depth).contiguous().unsqueeze(0);
    }
    return sample;
  };
  const int rounds = std::max(1, options.adapt.pseudo_label_rounds);
  AdaptSummary summary;
  for (int round = 0; round < rounds; ++round) {
    if (options.adapt.pseudo_label_rounds > 0) {
      LOG(INFO) << "Self-training round " << round + 1 << "/" << rounds;
      labels = ComputePseudoLabels(options, job, device, net);
    }
    AdaptOptions round_options = options.adapt;
    round_options.seed = options.adapt.seed + static_cast<uint64_t>(round);
    const AdaptSummary done = AdaptNetwork(round_options, job.all_problems.size(), load, device, net);
    if (round == 0) summary.first_loss = done.first_loss;
    summary.last_loss = done.last_loss;
    summary.steps += done.steps;
    summary.seconds += done.seconds;
  }
  SaveCheckpoint(path, *net, net->options);
  bridge::WriteFileAtomically(key_path, [&](std::ostream& out) { out << key; }, false);
  LOG(INFO) << "Adapted to the workspace in " << summary.steps << " steps (" << summary.seconds << " s, loss "
            << summary.first_loss << " -> " << summary.last_loss << "); weights in " << path;
}

// Photometric maps of every reference whose outputs are missing (or all with
// overwrite), with progress and ETA.
void RunPhotometricPass(const DenseOptions& options, const DenseJob& job, const torch::Device& device,
                        WtMvsNet& net, DenseSummary* summary) {
  const auto start = std::chrono::steady_clock::now();
  const size_t total = job.problems.size();
  FeatureCache cache(int64_t{options.feature_cache_mb} << 20);
  for (size_t i = 0; i < total; ++i) {
    const bridge::SourceViews& problem = job.problems[i];
    const std::string& name = job.Name(problem.ref_id);
    if (!PhotometricMapsDue(options, job, problem)) {
      summary->skipped.push_back(name);
      continue;
    }
    const auto t0 = std::chrono::steady_clock::now();
    const NetworkSize size = ComputePhotometricMaps(options, job, problem, device, net, &cache);
    summary->processed.push_back(name);
    const auto now = std::chrono::steady_clock::now();
    const double seconds = std::chrono::duration<double>(now - t0).count();
    const double elapsed = std::chrono::duration<double>(now - start).count();
    const bridge::DepthRange& range = job.ranges.at(problem.ref_id);
    std::string sources;
    for (bridge::image_t id : problem.src_ids) sources += " " + job.Name(id);
    LOG(INFO) << "[" << i + 1 << "/" << total << "] " << name << " " << size.width << "x" << size.height
              << (size.turned ? " (turned 90 deg: sources above/below)" : "") << " depth [" << range.min
              << ", " << range.max << "] (" << range.origin << ") sources:" << sources << "; " << seconds
              << " s, ETA " << static_cast<int64_t>(elapsed / summary->processed.size() * (total - i - 1)) << " s";
  }
  if (options.feature_cache_mb > 0 && cache.hits() + cache.misses() > 0) {
    LOG(INFO) << "FPN features: " << cache.hits() << " of " << cache.hits() + cache.misses()
              << " views from the cache (" << cache.size() << " kept, " << (cache.bytes() >> 20) << " MB)";
  }
}

// WTMVS.refine_geometric_iterations > 0: the reference's photometric depth
// refined against its sources' images and photometric depth maps (the
// geometric term, model/refine/patch_match_refinement.h); pixels the
// refinement matches take its depth, the others keep the photometric one.
bridge::Mat RefineForConsistency(const DenseOptions& options, const DenseJob& job, const bridge::SourceViews& problem,
                                 const DepthLoader& load) {
  bridge::Mat depth = *load(problem.ref_id);
  std::vector<bridge::image_t> source_ids;
  std::vector<fusion::DepthView> source_depths;
  for (bridge::image_t id : FirstSources(problem, options.refine.geometric_max_sources)) {
    const bridge::Mat* d = load(id);
    if (d == nullptr) continue;
    source_ids.push_back(id);
    source_depths.push_back({d, job.cameras.at(id).Rescaled(d->width, d->height)});
  }
  if (source_ids.empty()) return depth;
  const std::string confidence_path = job.ws.ConfidenceMapPath(job.Name(problem.ref_id));
  bridge::Mat confidence;
  if (bridge::FileExists(confidence_path)) confidence = bridge::ReadMat(confidence_path, bridge::MapKind::kConfidence);
  if (!confidence.SameSize(depth)) confidence = bridge::Mat();
  RefineOptions refine = options.refine;
  refine.num_iterations = options.refine.geometric_iterations;
  refine.pixel_sources = 0;  // the bound (RefineOptions::bound_geometric_costs) picks the geometric pass's windows
  refine.segment_planes = options.refine.segment_planes && options.refine.geometric_segment_planes;
  refine.seed = options.refine.seed + problem.ref_id + (uint64_t{1} << 32);
  // The start and the output are the same map: the refinement reads it whole before the matched pixels are written.
  RefineReference("geometric refinement", job, problem.ref_id, source_ids, depth, confidence, refine, source_depths,
                  &depth);
  return depth;
}

// Geometric maps: each reference's photometric depth (refined for
// consistency first, WTMVS.refine_geometric_iterations) filtered for
// agreement with its sources' (recomputed when missing or stale).
void RunGeometricPass(const DenseOptions& options, const DenseJob& job, DenseSummary* summary) {
  std::map<bridge::image_t, bridge::Mat> maps;
  const DepthLoader load = [&](bridge::image_t id) -> const bridge::Mat* {
    auto it = maps.find(id);
    if (it != maps.end()) return &it->second;
    const std::string path = job.ws.DepthMapPath(job.Name(id), InputType::kPhotometric);
    if (!bridge::FileExists(path)) return nullptr;
    return &maps.emplace(id, bridge::ReadMat(path, bridge::MapKind::kDepth)).first->second;
  };
  for (const bridge::SourceViews& problem : job.problems) {
    const std::string& name = job.Name(problem.ref_id);
    if (!options.overwrite && !GeometricStale(job.ws, job.model, problem)) continue;
    bridge::Mat consistent;  // WTMVS.refine_geometric_iterations: the reference's depth, refined
    const DepthLoader load_refined = [&](bridge::image_t id) -> const bridge::Mat* {
      return id == problem.ref_id ? &consistent : load(id);
    };
    const bool refine = options.refine.geometric_iterations > 0 && load(problem.ref_id) != nullptr;
    if (refine) consistent = RefineForConsistency(options, job, problem, load);
    const ReferenceDepthViews depths = LoadReferenceDepthViews(job, problem, refine ? load_refined : load);
    bridge::Mat filtered = FilterAgainstSources(options, depths);
    if (filtered.data.empty()) continue;
    if (options.FillsOcclusions(problem.src_ids.size()) && !depths.neighbours.empty()) {
      const auto begin = std::chrono::steady_clock::now();
      size_t filled = 0;
      filtered = fusion::FillOccludedPixels(filtered, 0, depths.views, depths.neighbours, options.occlusion_fill_options,
                                            &filled);
      LOG(INFO) << name << ": occlusion fill filled " << 100.0 * filled / filtered.data.size() << " % of the pixels in "
                << std::chrono::duration<double>(std::chrono::steady_clock::now() - begin).count() << " s";
    }
    WriteDepthAndNormals(job.ws, name, InputType::kGeometric, filtered,
                         job.cameras.at(problem.ref_id).Rescaled(filtered.width, filtered.height));
    summary->filtered.push_back(name);
  }
}

// fusion.cfg lists every image with geometric maps (all shards'); a missing
// patch-match.cfg is written for COLMAP's tools. Returns fusion.cfg's images.
std::vector<std::string> WriteStereoConfigs(const bridge::Workspace& ws) {
  std::vector<std::string> fused;
  for (const auto& image_name : ws.ImageNames()) {
    if (OutputsExist(ws, image_name, InputType::kGeometric)) fused.push_back(image_name);
  }
  bridge::WriteFusionConfig(ws.FusionConfigPath(), fused);
  if (!bridge::FileExists(ws.PatchMatchConfigPath())) {
    std::vector<bridge::PatchMatchProblemSpec> auto_specs;
    for (const auto& image_name : ws.ImageNames()) {
      auto_specs.push_back({image_name, bridge::PatchMatchProblemSpec::Sources::kAuto, 20, {}});
    }
    bridge::WritePatchMatchConfig(ws.PatchMatchConfigPath(), auto_specs);
  }
  return fused;
}

// WTMVS.fusion (auto: colmap stereo_fusion when installed, else built-in) and
// the optional Poisson mesh.
void RunFusionAndMeshing(const DenseOptions& options, const bridge::Workspace& ws, int num_images,
                         DenseSummary* summary) {
  const bool have_colmap = !bridge::FindColmapBinary().empty() || !options.stereo_fusion.colmap_binary.empty();
  const std::string method = options.fusion == "auto" ? (have_colmap ? "colmap" : "builtin") : options.fusion;
  const std::string output = bridge::JoinPaths(ws.path(), "fused.ply");
  if (method == "colmap") {
    const fusion::StereoFusionResult result = fusion::RunStereoFusion(ws.path(), output, num_images, options.stereo_fusion);
    if (result.exit_code != 0) {
      bridge::ThrowInputError(output, Str("colmap stereo_fusion failed (exit ", result.exit_code, "), see ",
                                          result.log_path));
    }
    summary->fused_points = result.num_points;
    LOG(INFO) << "colmap stereo_fusion: " << result.num_points << " points in " << output;
  } else if (method == "builtin") {
    if (options.fusion == "auto") LOG(INFO) << "colmap not found: using the built-in fusion";
    summary->fused_points =
        static_cast<long long>(fusion::RunBuiltinFusion(ws.path(), output, options.builtin_fusion).num_points);
  }
  if (options.poisson_mesh) {
    const std::string mesh = bridge::JoinPaths(ws.path(), "meshed-poisson.ply");
    fusion::RunPoissonMesher(output, mesh, options.poisson_options, options.stereo_fusion.colmap_binary);
    LOG(INFO) << "colmap poisson_mesher: " << mesh;
  }
}

}  // namespace

DenseSummary RunDense(const DenseOptions& options) {
  options.Check();
  RuntimeOptions runtime;
  runtime.device = options.device;
  runtime.num_threads = options.num_threads;
  runtime.precision = options.precision;
  runtime.gemm_backend = options.gemm_backend;
  const torch::Device device = ConfigureRuntime(runtime);
  DenseJob job(options.workspace_path);
  PlanDenseJob(options, &job);
  WtMvsNet net = LoadNetwork(options, device, job.problems.size());
  AdaptNetworkToWorkspace(options, job, device, net);
  DenseSummary summary;
  RunPhotometricPass(options, job, device, net, &summary);
  RunGeometricPass(options, job, &summary);
  const std::vector<std::string> fused = WriteStereoConfigs(job.ws);
  RunFusionAndMeshing(options, job.ws, static_cast<int>(fused.size()), &summary);
  LOG(INFO) << "Dense: " << summary.processed.size() << " computed, " << summary.skipped.size() << " skipped, "
            << summary.filtered.size() << " filtered; fusion.cfg lists " << fused.size() << " images";
  return summary;
}

}  // namespace wtmvs::model
