#!/usr/bin/env bash
# Trains the default model on synthesized BlendedMVS-layout scenes. Resumable:
# rerun the same command to continue from OUT/last.ckpt (Ctrl-C checkpoints).
#
#   examples/train_default_model.sh PATH/TO/colmap-wtmvs WORK_DIR [threads] [recipe]
#
# Recipe v1 (default; docs/model-card.md): fine-tunes the v0 weights
# (model/weights/wtmvsnet_synth_v0.ckpt) on
#   - 120 clutter scenes (seeds 10000-10119): 10-30 floating boxes, spheres,
#     cylinders, discs and rods over a room, terrain or buildings; photo
#     textures from the training half of the texture pool mixed with
#     procedural, uniform and glossy materials; cast shadows; random rigs
#     (orbits, sideways and forward walks, 3-30 deg between neighbours, focal
#     0.6-1.5 x width, jitter, roll); exposure, white balance, noise, blur,
#     JPEG; 10 views of 384x320; pair.txt by dense's own rule (colmap);
#   - 24 recipe-v0 scenes (seeds 1000-1023) so that narrow arcs stay learnt;
# 3 views per sample, 256x320 random crops, 4 epochs of 250 steps, Adam 5e-4
# halved after epochs 2 and 3. Validation data never enters: seeds >= 5000,
# the texture pool's validation half, Middlebury, the temple ring.
#
# Recipe v0 (the first shipped weights): WTMVS_RECIPE=v0, see the model card.
set -euo pipefail
HERE="$(cd "$(dirname "$0")" && pwd)"
CLI="${1:?path to colmap-wtmvs}"
WORK="${2:?work folder}"
THREADS="${3:-0}"
RECIPE="${4:-${WTMVS_RECIPE:-v1}}"
DATA="$WORK/train_data"

synth_v0() {  # ROOT SEED COUNT
  "$CLI" synth --workspace_path "$1" --Synth.output_type blendedmvs --Synth.num_scenes "$3" \
    --Synth.seed "$2" --Synth.num_images 12 --Synth.width 320 --Synth.height 256 --Synth.arc_deg 70
}
synth_v1() {  # ROOT SEED COUNT
  "$CLI" synth --workspace_path "$1" --Synth.output_type blendedmvs --Synth.num_scenes "$3" \
    --Synth.seed "$2" --Synth.scene_type clutter --Synth.appearance photo --Synth.pair_rule colmap \
    --Synth.num_images 10 --Synth.width 384 --Synth.height 320
}

if [ "$RECIPE" = v0 ]; then
  if [ ! -f "$DATA/.complete" ]; then
    rm -rf "$DATA"
    synth_v0 "$DATA" 1000 64
    touch "$DATA/.complete"
  fi
  exec "$CLI" train --dataset_path "$DATA" --output_path "$WORK/checkpoints" --resume 1 \
    --WTMVS.preset paper --WTMVS.num_threads "$THREADS" \
    --Train.num_views 3 --Train.height 128 --Train.width 160 \
    --Train.num_epochs 16 --Train.max_steps_per_epoch 500 --Train.log_every 25 --Train.seed 0
fi

if [ ! -f "$DATA/.complete" ]; then
  rm -rf "$DATA"
  mkdir -p "$DATA"
  # Two processes (one per core); the scenes do not depend on each other.
  synth_v1 "$DATA/v1_a" 10000 60 > "$WORK/synth_a.log" 2>&1 &
  synth_v1 "$DATA/v1_b" 10060 60 > "$WORK/synth_b.log" 2>&1 &
  synth_v0 "$DATA/v0" 1000 24 > "$WORK/synth_v0.log" 2>&1
  wait
  (cd "$DATA" && ls -d v1_a/scene_* v1_b/scene_* v0/scene_*) > "$DATA/list.txt"
  touch "$DATA/.complete"
fi
"$CLI" train --dataset_path "$DATA" --output_path "$WORK/checkpoints" --resume 1 \
  --init_checkpoint "$HERE/../model/weights/wtmvsnet_synth_v0.ckpt" --WTMVS.num_threads "$THREADS" \
  --Train.num_views 3 --Train.height 256 --Train.width 320 --Train.learning_rate 5e-4 \
  --Train.num_epochs 4 --Train.lr_milestones 2,3 --Train.max_steps_per_epoch 250 --Train.log_every 25 \
  --Train.seed 1
