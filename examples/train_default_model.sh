#!/usr/bin/env bash
# Trains the default model on synthesized BlendedMVS-layout scenes. Resumable:
# rerun the same command to continue from OUT/last.ckpt (Ctrl-C checkpoints).
#
#   examples/train_default_model.sh PATH/TO/colmap-wtmvs WORK_DIR [threads]
#
# Recipe v0 (docs/model-card.md; the shipped weights): 64 training scenes,
# seeds 1000-1063, 12 views of 320x256 on a 70-degree arc; 3 views per sample,
# 128x160 random crops, paper preset, 16 epochs of 500 steps, Adam 1e-3 halved
# after epochs 6, 8, 12. Validation scenes use seeds >= 5000 (never trained on).
set -euo pipefail
CLI="${1:?path to colmap-wtmvs}"
WORK="${2:?work folder}"
THREADS="${3:-0}"
DATA="$WORK/train_data"
if [ ! -f "$DATA/.complete" ]; then
  rm -rf "$DATA"
  "$CLI" synth --workspace_path "$DATA" --Synth.output_type blendedmvs --Synth.num_scenes 64 \
    --Synth.seed 1000 --Synth.num_images 12 --Synth.width 320 --Synth.height 256 --Synth.arc_deg 70
  touch "$DATA/.complete"
fi
"$CLI" train --dataset_path "$DATA" --output_path "$WORK/checkpoints" --resume 1 \
  --WTMVS.preset paper --WTMVS.num_threads "$THREADS" \
  --Train.num_views 3 --Train.height 128 --Train.width 160 \
  --Train.num_epochs 16 --Train.max_steps_per_epoch 500 --Train.log_every 25 --Train.seed 0
