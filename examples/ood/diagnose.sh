#!/usr/bin/env bash
# One-factor-at-a-time diagnosis of a checkpoint on the training recipe's
# scene (object, seed 5000, 12 views of 320x256, basic appearance, 70-degree
# arc, 4 sources): each row changes one factor and prints the photometric
# maps' share of GT pixels within 1 % of the depth range (no confidence
# filter) and the geometric maps' coverage.
#
#   examples/ood/diagnose.sh PATH/TO/colmap-wtmvs CHECKPOINT WORK_DIR [threads]
set -euo pipefail
CLI="${1:?colmap-wtmvs}"
CKPT="$(realpath "${2:?checkpoint}")"
WORK="${3:?work folder}"
THREADS="${4:-0}"
mkdir -p "$WORK"
BASE=(--Synth.seed 5000 --Synth.num_images 12)
S="--Synth.width 320 --Synth.height 256"

# row NAME "SYNTH OPTIONS" "DENSE OPTIONS"
row() {
  local ws="$WORK/$1"
  if [ ! -f "$ws/gt/points.ply" ]; then
    # shellcheck disable=SC2086
    "$CLI" synth --workspace_path "$ws" "${BASE[@]}" $2 > "$ws.synth.log" 2>&1
  fi
  # shellcheck disable=SC2086
  "$CLI" dense --workspace_path "$ws" --WTMVS.checkpoint "$CKPT" --WTMVS.overwrite 1 --WTMVS.fusion none \
    --WTMVS.min_confidence 0 --WTMVS.num_threads "$THREADS" $3 > "$ws.dense.log" 2>&1
  local p g
  p=$("$CLI" eval --workspace_path "$ws" --input_type photometric 2>/dev/null | awk '/^mean/ {print $6}')
  g=$("$CLI" eval --workspace_path "$ws" --input_type geometric 2>/dev/null | awk '/^mean/ {print $2}')
  printf "| %s | %s | %s | %s | %s |\n" "$1" "${2#$S }" "$3" "$p" "$g"
}

echo "| row | synth | dense | photometric <1 % | geometric coverage |"
echo "|---|---|---|---|---|"
row base "$S --Synth.arc_deg 70" ""
# Baseline: the neighbour angle alone (same scene, same textures).
row arc140 "$S --Synth.arc_deg 140" ""
row arc200 "$S --Synth.arc_deg 200" ""
# Sources: the nearest only, at the narrow and the wide spacing.
row base_1src "$S --Synth.arc_deg 70" "--WTMVS.num_src_images 1"
row arc200_1src "$S --Synth.arc_deg 200" "--WTMVS.num_src_images 1"
# Texture: photographs of the held-out half, same geometry and cameras.
row tex_val "$S --Synth.arc_deg 70 --Synth.appearance rich --Synth.texture_split val" ""
# Depth range: the same scene, hypotheses spread over a 2x wider range.
row range_wide "$S --Synth.arc_deg 70" "--WTMVS.depth_min 1.5 --WTMVS.depth_max 12"
# Image size (disparities in pixels double): 640x512.
row size640 "--Synth.width 640 --Synth.height 512 --Synth.arc_deg 70" ""
# Layout: the walk scene kind with the basic appearance.
row walk "$S --Synth.scene_type walk" ""
