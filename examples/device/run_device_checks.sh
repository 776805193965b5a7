#!/usr/bin/env bash
# On a machine with an NVIDIA GPU and PyTorch (the device tool's), from the
# repository root, with the bundle of examples/device/make_bundle.sh carried
# in .device/:
#
#   examples/device/run_device_checks.sh [checks|train|all] [TRAIN_MINUTES]   (defaults: all, 4)
#
# checks: the CUDA tests (CPU and CUDA photometric depth maps of the shipped
#   weights agree, tests/e2e/cuda_device_test.cc; runtime device rules), the
#   bench's full pass at 864x1152 N = 5 and a 256x320 3-view training step on
#   the GPU, and `dense --WTMVS.device cuda` timed on a synthesized 10-view
#   1152x864 scene.
# train: synthesizes 64 recipe-v2 clutter scenes (seeds 13000-13063, never a
#   validation seed, training-half textures only) and fine-tunes the shipped
#   weights on the GPU for TRAIN_MINUTES minutes (epochs of 100 steps; the run
#   is stopped by `timeout`, on which the trainer saves its state), then
#   copies that checkpoint and its moving average to $OUT.
# Everything it prints goes to $OUT/device.log too (the device tool brings
# $OUT back). Exit status: 0 when every check passed.
set -uo pipefail
MODE=${1:-all}
MINUTES=${2:-4}
OUT=${OUT:-$PWD/device_out}
B=/tmp/wtmvs-device
mkdir -p "$OUT"
LOG="$OUT/device.log"
log() { echo "[$(date +%T)] $*" | tee -a "$LOG"; }
step() { log "\$ $*"; "$@" 2>&1 | tee -a "$LOG"; local rc=${PIPESTATUS[0]}; log "exit $rc"; return "$rc"; }

[ -f .device/bundle.tar.xz ] || { log "no .device/bundle.tar.xz: run examples/device/make_bundle.sh here first"; exit 2; }
rm -rf "$B" && mkdir -p "$B" && tar -xJf .device/bundle.tar.xz -C "$B" || exit 2
TORCH=$(python3 -c 'import os, torch; print(os.path.dirname(torch.__file__))') || exit 2
have=$(python3 -c 'import torch; print(torch.__version__)')
want=$(cat "$B/torch_version")
log "PyTorch $have (bundle built for $want), $(nproc) CPU cores"
[ "$have" = "$want" ] || { log "LibTorch mismatch: rebuild the bundle against torch $have"; exit 3; }
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader 2>&1 | tee -a "$LOG"

libs="$B/lib:$TORCH/lib"
for d in "$(dirname "$TORCH")"/nvidia/*/lib "$(dirname "$TORCH")"/nvidia/*/*/lib; do
  [ -d "$d" ] && libs="$libs:$d"
done
export LD_LIBRARY_PATH="$libs${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
missing=$(ldd "$B"/bin/* | grep "not found" | sort -u)
[ -z "$missing" ] || { log "libraries not found: $missing"; exit 4; }
# The programs look for the shipped weights under the source path they were
# built in, and the synthesizer for its photographs at Debian's paths.
src=$(cat "$B/source_dir")
if [ ! -e "$src" ]; then mkdir -p "$(dirname "$src")" && ln -s "$PWD" "$src"; fi
cp -rn "$B/textures/." / 2>/dev/null
CLI="$B/bin/colmap-wtmvs"
WORK=/tmp/wtmvs-work
mkdir -p "$WORK"
failed=0

if [ "$MODE" = checks ] || [ "$MODE" = all ]; then
  step "$B/bin/wtmvs_model_runtime" || failed=1
  step "$B/bin/wtmvs_model_cuda_backend" || failed=1
  WTMVS_REQUIRE_CUDA=1 step "$B/bin/wtmvs_e2e_cuda_device" || failed=1
  step "$B/bin/wtmvs_wtmvsnet_bench" --device cuda --height 864 --width 1152 --views 5 --reps 5 --blocks 0 --fused 2 || failed=1
  step "$B/bin/wtmvs_wtmvsnet_bench" --device cuda --height 256 --width 320 --views 3 --reps 5 --backward 1 --fused 2 || failed=1
  rm -rf "$WORK/dense864"
  step "$CLI" synth --workspace_path "$WORK/dense864" --Synth.num_images 10 --Synth.width 1152 --Synth.height 864 \
    --Synth.seed 5210 --Synth.arc_deg 90 || failed=1
  t0=$(date +%s%N)
  # The network on the GPU alone: the photometric refinement and the geometric pass (on by default) run on the CPU.
  step "$CLI" dense --workspace_path "$WORK/dense864" --WTMVS.device cuda --WTMVS.fusion none \
    --WTMVS.refine_iterations 0 --WTMVS.refine_geometric_iterations 0 || failed=1
  log "dense on the GPU: $(( ($(date +%s%N) - t0) / 1000000 )) ms wall for 10 views (model loading included)"
  step "$CLI" eval --workspace_path "$WORK/dense864" --input_type photometric || failed=1
fi

if [ "$MODE" = train ] || [ "$MODE" = all ]; then
  DATA="$WORK/train_data"
  rm -rf "$DATA" && mkdir -p "$DATA"
  log "synthesizing 64 training scenes on $(nproc) cores"
  for k in $(seq 0 15); do
    "$CLI" synth --workspace_path "$DATA/part_$k" --Synth.output_type blendedmvs --Synth.num_scenes 4 \
      --Synth.seed $((13000 + 4 * k)) --Synth.scene_type clutter --Synth.appearance photo --Synth.pair_rule colmap \
      --Synth.num_images 10 --Synth.width 384 --Synth.height 320 \
      --Synth.rig_min_spacing_deg 6 --Synth.rig_max_spacing_deg 45 > "$WORK/synth_$k.log" 2>&1 &
  done
  wait
  (cd "$DATA" && ls -d part_*/scene_*) > "$DATA/list.txt"
  log "$(wc -l < "$DATA/list.txt") scenes; training for $MINUTES minutes"
  rm -rf "$WORK/ckpt"
  timeout -k 60 "${MINUTES}m" "$CLI" train --dataset_path "$DATA" --output_path "$WORK/ckpt" --resume 1 \
    --init_checkpoint model/weights/wtmvsnet_synth.ckpt --WTMVS.device cuda \
    --Train.num_views 3 --Train.source_pool 4 --Train.height 256 --Train.width 320 --Train.learning_rate 2e-4 \
    --Train.num_epochs 1000 --Train.lr_milestones 999 --Train.max_steps_per_epoch 100 --Train.seed 5 --Train.ema_decay 0.995 \
    --Train.log_every 25 2>&1 | tee -a "$LOG" | grep -E "step|epoch|rror" | tail -n 40
  # `timeout` sends SIGTERM: the trainer ends its step and saves last.ckpt
  # (with last.ema.ckpt, the moving average), the state to resume from.
  if [ -f "$WORK/ckpt/last.ckpt" ]; then
    cp "$WORK/ckpt/last.ckpt" "$OUT/device_model.ckpt"
    [ -f "$WORK/ckpt/last.ema.ckpt" ] && cp "$WORK/ckpt/last.ema.ckpt" "$OUT/device_model.ema.ckpt"
    log "checkpoint last.ckpt -> \$OUT/device_model.ckpt (+ .ema.ckpt)"
  else
    log "no checkpoint written"; failed=1
  fi
fi
log "done, failed=$failed"
exit "$failed"
