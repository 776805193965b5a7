// Options of the training data and loop, without LibTorch, so that the CLI
// can parse and check them without including the network.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "model/wtmvsnet_options.h"

namespace wtmvs::train {

struct DatasetOptions {
  int num_views = 5;
  // Crop size (multiples of 32 recommended); <= 0 keeps the full image.
  int height = 512;
  int width = 640;
  // Random crop position (else centred).
  bool random_crop = true;
  // DTU lighting index 0-6, or -1 for a random one per sample.
  int lighting = -1;
  // Sources drawn at random (order kept) from the first source_pool of
  // pair.txt's ranking; 0 = always the first num_views - 1.
  int source_pool = 0;
  // > 0: each sample has between min_num_views and num_views views (drawn
  // uniformly), e.g. 2 so that two-view pairs are seen; 0: always num_views.
  int min_num_views = 0;

  void Check() const;  // throws std::invalid_argument
};

struct TrainOptions {
  std::string dataset_type = "blendedmvs";
  std::string dataset_path;
  std::string output_path;  // checkpoints: OUTPUT/model_{epoch:06d}.ckpt and OUTPUT/last.ckpt
  DatasetOptions data;
  model::WtMvsNetOptions network = model::WtMvsNetOptions::Paper();
  model::LossOptions loss;
  int num_epochs = 16;
  double learning_rate = 1e-3;
  std::vector<int> lr_milestones = {6, 8, 12};  // epochs after which lr *= lr_gamma
  double lr_gamma = 0.5;
  double weight_decay = 0.0;
  // Steps per epoch (0 = the whole dataset).
  int max_steps_per_epoch = 0;
  uint64_t seed = 0;
  // Continue from OUTPUT/last.ckpt (weights, optimizer, epoch).
  bool resume = false;
  // Log a progress line every this many steps.
  int log_every = 10;
  // "cpu", "cuda", "cuda:N" (see model::ConfigureRuntime).
  std::string device = "cpu";
  // Optional initial weights: a PyTorch state dict and its key map
  // ("identity", "transmvsnet"); keys that do not fit are skipped and logged.
  std::string init_state_dict;
  std::string init_key_map = "identity";
  // Optional initial weights from one of our checkpoints (fine-tuning): the
  // network options and weights are taken from it, the epoch and step start
  // at 0. Ignored when resuming from OUTPUT/last.ckpt.
  std::string init_checkpoint;
  // Exponential moving average of the weights (0: off). When on, each
  // checkpoint model_N.ckpt / last.ckpt has a sibling model_N.ema.ckpt /
  // last.ema.ckpt holding ema <- decay * ema + (1 - decay) * weights after
  // every step (buffers copied), started from the initial weights; resuming
  // continues it from last.ema.ckpt.
  double ema_decay = 0.0;

  void Check() const;  // throws std::invalid_argument
};

// "model_000003.ckpt" -> "model_000003.ema.ckpt".
std::string EmaCheckpointPath(const std::string& checkpoint_path);

}  // namespace wtmvs::train
