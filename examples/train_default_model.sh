#!/usr/bin/env bash
# Trains the default model on synthesized BlendedMVS-layout scenes. Resumable:
# rerun the same command to continue from OUT/last.ckpt (Ctrl-C checkpoints);
# each data set is synthesized once (its .complete marker).
#
#   examples/train_default_model.sh PATH/TO/colmap-wtmvs WORK_DIR [threads] [recipe]
#
# Recipe v7 (default; docs/model-card.md "v7 (shipped)"): recipe v6, then a
# fourth fine-tuning, seed 9, from stage 3's moving average on 120 new clutter
# scenes (seeds 17000-17119, the same settings) and 40 walk scenes (seeds
# 17200-17239: the walk kind with the photo appearance, low-texture share 0.3,
# 10 views of 384x320, walk length / focal 5 / 0.8, 8 / 1.0, 12 / 1.2 and
# 16 / 0.7, 10 scenes each) into WORK/checkpoints_v7; v7 is
# WORK/checkpoints_v7/model_000003.ema.ckpt.
#
# Recipe v6 (WTMVS_RECIPE=v6; docs/model-card.md "v6"): three fine-tunings
# from the v4 weights (from git history, commit 845d197), 5 views, 256x320
# crops, 3 epochs of 300 steps each, Adam 2e-4 halved after epoch 2, moving
# average 0.995:
#   1. seed 5 on 60 clutter scenes (seeds 11000-11059, 6-45 deg between
#      neighbours, low-texture share 0.3) into WORK/checkpoints_v5_stage1;
#   2. seed 6 from stage 1's moving average on those and 60 more (seeds
#      15000-15059, the same settings) into WORK/checkpoints_v5;
#   3. seed 7 from stage 2's moving average on 120 new scenes (seeds
#      16000-16119, the same settings) into WORK/checkpoints_v6;
# v6 is WORK/checkpoints_v6/model_000003.ema.ckpt.
#
# Recipe v5 (WTMVS_RECIPE=v5): stages 1 and 2 of recipe v6; v5 is
# WORK/checkpoints_v5/model_000003.ema.ckpt.
#
# Recipe v4 (WTMVS_RECIPE=v4): recipe v3 once more from the v3
# weights (from git history, commit f15a908), seed 4: same data, 5 views,
# 256x320 crops, 3 epochs of 200 steps, Adam 2e-4 halved after epoch 2,
# moving average 0.995; v4 is WORK/checkpoints_v4/model_000003.ema.ckpt.
#
# Recipe v3 (WTMVS_RECIPE=v3; docs/model-card.md): fine-tunes the v2 weights (from
# git history, commit bb15361) on recipe v2's data with 5 views per sample
# (the reference and its best 4 sources, as dense feeds the network; v2: 3),
# 256x320 crops, 3 epochs of 200 steps, Adam 2e-4 halved after epoch 2, and a
# moving average of the weights (decay 0.995): v3 is
# WORK/checkpoints_v3/model_000003.ema.ckpt.
#
# Recipe v2 (WTMVS_RECIPE=v2): fine-tunes the v1 weights
# (model/weights/wtmvsnet_synth_v1.ckpt) on recipe v1's data plus
#   - 120 clutter scenes (seeds 11000-11119) like v1's but with 6-45 deg
#     between neighbouring views (v1: 3-30);
# 3 views per sample whose 2 sources are drawn from pair.txt's best 4
# (v1: always the best 2), 256x320 random crops, 5 epochs of 250 steps, Adam
# 3e-4 halved after epochs 3 and 4.
#
# Recipe v1 (WTMVS_RECIPE=v1): fine-tunes the v0 weights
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
# halved after epochs 2 and 3.
#
# Recipe v0 (the first shipped weights): WTMVS_RECIPE=v0, see the model card.
#
# Validation data never enters any recipe: seeds >= 5000 and < 10000, the
# texture pool's validation half, Middlebury, the temple ring.
set -euo pipefail
HERE="$(cd "$(dirname "$0")" && pwd)"
CLI="${1:?path to colmap-wtmvs}"
WORK="${2:?work folder}"
THREADS="${3:-0}"
RECIPE="${4:-${WTMVS_RECIPE:-v7}}"
DATA="$WORK/train_data"
WEIGHTS="$HERE/../model/weights"

synth_v0() {  # ROOT SEED COUNT
  "$CLI" synth --workspace_path "$1" --Synth.output_type blendedmvs --Synth.num_scenes "$3" \
    --Synth.seed "$2" --Synth.num_images 12 --Synth.width 320 --Synth.height 256 --Synth.arc_deg 70
}
# COUNT scenes of 10 views of 384x320 with photo textures and pair.txt by
# dense's own rule (recipes v1-v7), the scene kind's options after COUNT.
synth_photo() {  # ROOT SEED COUNT OPTION...
  "$CLI" synth --workspace_path "$1" --Synth.output_type blendedmvs --Synth.num_scenes "$3" \
    --Synth.seed "$2" --Synth.appearance photo --Synth.pair_rule colmap \
    --Synth.num_images 10 --Synth.width 384 --Synth.height 320 "${@:4}"
}
synth_clutter() {  # ROOT SEED COUNT MIN_SPACING_DEG MAX_SPACING_DEG [LOW_TEXTURE_SHARE]
  synth_photo "$1" "$2" "$3" --Synth.scene_type clutter \
    --Synth.rig_min_spacing_deg "$4" --Synth.rig_max_spacing_deg "$5" --Synth.low_texture_share "${6:--1}"
}
synth_walk() {  # ROOT SEED COUNT WALK_LENGTH FOCAL_FACTOR LOW_TEXTURE_SHARE
  synth_photo "$1" "$2" "$3" --Synth.scene_type walk \
    --Synth.walk_length "$4" --Synth.focal_factor "$5" --Synth.low_texture_share "$6"
}
# Synthesizes one data set into DATA/NAME unless it is complete.
synth_set() {  # NAME KIND SEED COUNT [the kind's arguments...]
  local name="$1" kind="$2"
  shift 2
  [ -f "$DATA/$name/.complete" ] && return 0
  rm -rf "${DATA:?}/$name"
  "synth_$kind" "$DATA/$name" "$@" > "$WORK/synth_$name.log" 2>&1
  touch "$DATA/$name/.complete"
}
# Waits for every background job and fails if one failed. A plain `wait`
# returns 0 whatever its jobs returned, and write_list would then list the
# scenes a failed synthesis left behind.
wait_all() {
  local pid status=0
  for pid in $(jobs -p); do wait "$pid" || status=$?; done
  return "$status"
}
# Lists the scenes of the named sets in DATA/list.txt.
write_list() {
  (cd "$DATA" && for set in "$@"; do ls -d "$set"/scene_*; done) > "$DATA/list.txt"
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

mkdir -p "$DATA"
# five_view_train BASE RECIPE SEED STEPS: the five-view fine-tuning of the
# checkpoint BASE on DATA/list.txt into WORK/checkpoints_RECIPE (recipes v3-v7).
five_view_train() {
  "$CLI" train --dataset_path "$DATA" --output_path "$WORK/checkpoints_$2" --resume 1 \
    --init_checkpoint "$1" --WTMVS.num_threads "$THREADS" \
    --Train.num_views 5 --Train.source_pool 4 --Train.height 256 --Train.width 320 --Train.learning_rate 2e-4 \
    --Train.num_epochs 3 --Train.lr_milestones 2 --Train.max_steps_per_epoch "$4" --Train.log_every 25 \
    --Train.seed "$3" --Train.ema_decay 0.995
}
# Weights committed at COMMIT, saved as WORK/wtmvsnet_synth_NAME.ckpt (through
# a temporary name, so a failed `git show` leaves no file a rerun would trust);
# prints that path. Call it in an assignment, so that under `set -e` a
# failure stops the script.
committed_weights() {  # COMMIT NAME
  local path="$WORK/wtmvsnet_synth_$2.ckpt"
  if [ ! -f "$path" ]; then
    # (errexit is off inside command substitution: each step returns on failure)
    git -C "$HERE/.." show "$1:model/weights/wtmvsnet_synth.ckpt" > "$path.tmp" || { rm -f "$path.tmp"; return 1; }
    mv "$path.tmp" "$path" || return 1
  fi
  echo "$path"
}
if [ "$RECIPE" = v5 ] || [ "$RECIPE" = v6 ] || [ "$RECIPE" = v7 ]; then
  synth_set v5_lt clutter 11000 60 6 45 0.3 &
  synth_set v5_new clutter 15000 60 6 45 0.3 &
  wait_all
  v4="$(committed_weights 845d197 v4)"
  write_list v5_lt
  five_view_train "$v4" v5_stage1 5 300
  write_list v5_lt v5_new
  five_view_train "$WORK/checkpoints_v5_stage1/model_000003.ema.ckpt" v5 6 300
  if [ "$RECIPE" = v5 ]; then exit 0; fi
  synth_set v6_a clutter 16000 60 6 45 0.3 &
  synth_set v6_b clutter 16060 60 6 45 0.3 &
  wait_all
  write_list v6_a v6_b
  five_view_train "$WORK/checkpoints_v5/model_000003.ema.ckpt" v6 7 300
  if [ "$RECIPE" = v6 ]; then exit 0; fi
  synth_set v7_a clutter 17000 60 6 45 0.3 &
  synth_set v7_b clutter 17060 60 6 45 0.3 &
  # (one statement each, not an && list, under which errexit would be off
  # inside synth_set and a failed synth would still be marked complete)
  (
    synth_set v7_w0 walk 17200 10 5 0.8 0.3
    synth_set v7_w1 walk 17210 10 8 1.0 0.3
    synth_set v7_w2 walk 17220 10 12 1.2 0.3
    synth_set v7_w3 walk 17230 10 16 0.7 0.3
  ) &
  wait_all
  write_list v7_a v7_b v7_w0 v7_w1 v7_w2 v7_w3
  five_view_train "$WORK/checkpoints_v6/model_000003.ema.ckpt" v7 9 300
  exit 0
fi

# Two processes at a time (one per core); the scenes do not depend on each other.
synth_set v1_a clutter 10000 60 3 30 &
synth_set v1_b clutter 10060 60 3 30 &
synth_set v0 v0 1000 24
wait_all
if [ "$RECIPE" = v1 ]; then
  write_list v1_a v1_b v0
  exec "$CLI" train --dataset_path "$DATA" --output_path "$WORK/checkpoints" --resume 1 \
    --init_checkpoint "$WEIGHTS/wtmvsnet_synth_v0.ckpt" --WTMVS.num_threads "$THREADS" \
    --Train.num_views 3 --Train.height 256 --Train.width 320 --Train.learning_rate 5e-4 \
    --Train.num_epochs 4 --Train.lr_milestones 2,3 --Train.max_steps_per_epoch 250 --Train.log_every 25 \
    --Train.seed 1
fi

synth_set v2_a clutter 11000 60 6 45 &
synth_set v2_b clutter 11060 60 6 45 &
wait_all
write_list v1_a v1_b v2_a v2_b v0
if [ "$RECIPE" = v4 ]; then v3="$(committed_weights f15a908 v3)"; five_view_train "$v3" v4 4 200; exit 0; fi
if [ "$RECIPE" = v3 ]; then v2="$(committed_weights bb15361 v2)"; five_view_train "$v2" v3 3 200; exit 0; fi
"$CLI" train --dataset_path "$DATA" --output_path "$WORK/checkpoints" --resume 1 \
  --init_checkpoint "$WEIGHTS/wtmvsnet_synth_v1.ckpt" --WTMVS.num_threads "$THREADS" \
  --Train.num_views 3 --Train.source_pool 4 --Train.height 256 --Train.width 320 --Train.learning_rate 3e-4 \
  --Train.num_epochs 5 --Train.lr_milestones 3,4 --Train.max_steps_per_epoch 250 --Train.log_every 25 \
  --Train.seed 2
