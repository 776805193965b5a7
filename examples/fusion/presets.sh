#!/usr/bin/env bash
# Fusion settings on the same depth maps, scored against exact GT: F-score at
# 0.2 % (and its precision) and 0.4 % of the median scene depth, points, wall
# time and peak RSS of each fusion. The scene: a synthesized 360-degree ring (20 views of 640x512,
# 18 deg apart, held-out textures), `dense` with its defaults and no fusion.
#
#   examples/fusion/presets.sh COLMAP_WTMVS WORK_DIR [seed]
#
# Rows: colmap stereo_fusion with COLMAP's defaults, with shallower
# traversals and fewer pixels per point; the built-in fusion, standard with
# both presets (--WTMVS.fusion_preset) and dynamic. Prints a Markdown table (docs/benchmarks.md).
set -euo pipefail
CLI="${1:?colmap-wtmvs}"
WORK="${2:?work folder}"
SEED="${3:-5300}"
WS="$WORK/ring_$SEED"
mkdir -p "$WORK"
if [ ! -f "$WS/stereo/fusion.cfg" ] || [ ! -s "$WS/stereo/fusion.cfg" ]; then
  rm -rf "$WS"
  "$CLI" synth --workspace_path "$WS" --Synth.seed "$SEED" --Synth.num_images 20 --Synth.width 640 \
    --Synth.height 512 --Synth.arc_deg 360 --Synth.appearance rich --Synth.texture_split val > "$WS.synth.log" 2>&1
  "$CLI" dense --workspace_path "$WS" --WTMVS.fusion none > "$WS.dense.log" 2>&1
fi
NUM=$(grep -vc '^\s*$' "$WS/stereo/fusion.cfg")

# "precision F" of a cloud at tau_rel TAU, from eval's "precision P%  recall R%  F-score F%" line.
precision_and_f() {  # PLY TAU
  "$CLI" eval --eval_type points --workspace_path "$WS" --input_path "$1" --Eval.tau_rel "$2" 2>&1 |
    sed -n 's/^precision \([0-9.]*\)%.*F-score \([0-9.]*\)%.*/\1 \2/p'
}

# Runs one fusion (time and peak RSS from GNU time) and scores it.
score() {  # LABEL OUTPUT COMMAND...
  local label="$1" out="$2"
  shift 2
  /usr/bin/time -f "%e %M" -o "$out.time" "$@" > "$out.log" 2>&1
  local p2 f2 f4 points secs kb
  read -r p2 f2 < <(precision_and_f "$out" 0.002)
  read -r _ f4 < <(precision_and_f "$out" 0.004)
  points=$(head -c 400 "$out" | grep -a -m1 'element vertex' | awk '{print $3}')
  read -r secs kb < "$out.time"
  echo "| $label | $f2 | $p2 | $f4 | $points | $secs | $((kb / 1024)) |"
}

echo "scene: synth seed $SEED, 20 views 640x512 on a 360-degree ring, $NUM images fused"
echo "| fusion | F @ 0.2 % | precision @ 0.2 % | F @ 0.4 % | points | s | peak MB |"
echo "|---|---|---|---|---|---|---|"
colmap_fusion() {  # LABEL NAME OPTIONS...
  local label="$1" name="$2"
  shift 2
  score "$label" "$WORK/$name.ply" colmap stereo_fusion --workspace_path "$WS" --output_path "$WORK/$name.ply" \
    --input_type geometric "$@"
}
colmap_fusion "colmap, COLMAP's defaults (traversal 100, min_num_pixels 5)" colmap_default
colmap_fusion "colmap, traversal 2, min_num_pixels 2" colmap_t2p2 \
  --StereoFusion.max_traversal_depth 2 --StereoFusion.min_num_pixels 2
colmap_fusion "colmap, traversal 2, min_num_pixels 3" colmap_t2p3 \
  --StereoFusion.max_traversal_depth 2 --StereoFusion.min_num_pixels 3
colmap_fusion "colmap, traversal 1, min_num_pixels 2" colmap_t1p2 \
  --StereoFusion.max_traversal_depth 1 --StereoFusion.min_num_pixels 2
colmap_fusion "colmap, traversal 5, min_num_pixels 3" colmap_t5p3 \
  --StereoFusion.max_traversal_depth 5 --StereoFusion.min_num_pixels 3
score "built-in standard, preset colmap (COLMAP's defaults)" "$WORK/builtin_standard.ply" \
  "$CLI" fusion --workspace_path "$WS" --output_path "$WORK/builtin_standard.ply" --WTMVS.fusion_preset colmap
score "built-in standard, preset dense (traversal 2, min_num_pixels 2)" "$WORK/builtin_t2p2.ply" \
  "$CLI" fusion --workspace_path "$WS" --output_path "$WORK/builtin_t2p2.ply" --WTMVS.fusion_preset dense
score "built-in dynamic" "$WORK/builtin_dynamic.ply" \
  "$CLI" fusion --workspace_path "$WS" --output_path "$WORK/builtin_dynamic.ply" --WTMVS.fusion_mode dynamic
