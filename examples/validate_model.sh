#!/usr/bin/env bash
# Validation figures of a checkpoint on held-out synthesized scenes (seeds
# 5000-5003, never used in training; the training scenes' kind and size:
# 12 views of 320x256 on a 70-degree arc). Prints, per scene and averaged over
# all pixels, the photometric maps' (every pixel, no confidence filter)
# mean absolute error relative to the depth range and the share of pixels
# within 0.5 / 1 / 2 % of the range, plus the geometric maps' coverage.
#
#   examples/validate_model.sh PATH/TO/colmap-wtmvs CHECKPOINT WORK_DIR [threads]
set -euo pipefail
CLI="${1:?colmap-wtmvs}"
CKPT="${2:?checkpoint}"
WORK="${3:?work folder}"
THREADS="${4:-0}"
mkdir -p "$WORK"
for seed in 5000 5001 5002 5003; do
  ws="$WORK/scene_$seed"
  if [ ! -f "$ws/gt/points.ply" ]; then
    "$CLI" synth --workspace_path "$ws" --Synth.seed "$seed" --Synth.num_images 12 --Synth.width 320 \
      --Synth.height 256 --Synth.arc_deg 70 > "$ws.synth.log" 2>&1
  fi
  "$CLI" dense --workspace_path "$ws" --WTMVS.checkpoint "$CKPT" --WTMVS.overwrite 1 --WTMVS.fusion none \
    --WTMVS.min_confidence 0 --WTMVS.num_threads "$THREADS" > "$ws.dense.log" 2>&1
  "$CLI" eval --workspace_path "$ws" --input_type photometric 2>/dev/null | grep "^mean" | sed "s/^mean/photometric_$seed/"
  "$CLI" eval --workspace_path "$ws" --input_type geometric 2>/dev/null | grep "^mean" | sed "s/^mean/geometric_$seed/"
done | tee "$WORK/scores.txt"
# Pixel counts are equal across scenes up to empty background: a plain mean.
awk '/^photometric/ {n++; for (i = 2; i <= NF; i++) { gsub("%", "", $i); s[i] += $i } }
     END { printf "mean over %d scenes: mae/range %.5f  <0.5%% %.1f%%  <1%% %.1f%%  <2%% %.1f%%\n",
           n, s[4] / n, s[5] / n, s[6] / n, s[7] / n }' "$WORK/scores.txt"
awk '/^geometric/ {n++; for (i = 2; i <= NF; i++) { gsub("%", "", $i); s[i] += $i } }
     END { printf "geometric maps: coverage %.1f%%  <1%% %.1f%%\n", s[2] / n, s[6] / n }' "$WORK/scores.txt"
