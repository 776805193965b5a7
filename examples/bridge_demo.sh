#!/usr/bin/env bash
# The bundled default job until `colmap-wtmvs dense` exists: a round trip of a
# synthesized scene through colmap-wtmvs's COLMAP bridge and the real COLMAP.
#
#   1. synthesize a textured 10-view scene with exact depth/normal maps
#   2. our BIN -> TXT, COLMAP's TXT -> BIN: cameras.bin must be byte-identical
#   3. validate the workspace, pick source views and depth ranges
#   4. `colmap stereo_fusion` on our GT maps -> fused.ply
#
#   examples/bridge_demo.sh PATH/TO/colmap-wtmvs OUTPUT_DIR
set -euo pipefail
CLI="${1:?path to colmap-wtmvs}"
OUT="${2:?output folder}"
rm -rf "$OUT"
mkdir -p "$OUT"
WS="$OUT/workspace"

echo "== 1. synthesize $WS"
"$CLI" synth --workspace_path "$WS" --Synth.num_images 10 --Synth.width 320 --Synth.height 240 \
  --Synth.write_gt_as_stereo 1

echo "== 2. sparse model round trip through colmap model_converter"
"$CLI" model_converter --input_path "$WS/sparse" --output_path "$OUT/ours_txt" --output_type TXT
mkdir -p "$OUT/colmap_bin"
colmap model_converter --input_path "$OUT/ours_txt" --output_path "$OUT/colmap_bin" --output_type BIN \
  > "$OUT/model_converter.log" 2>&1
if cmp -s "$WS/sparse/cameras.bin" "$OUT/colmap_bin/cameras.bin"; then
  echo "cameras.bin: byte-identical after our TXT -> COLMAP's BIN"
else
  echo "cameras.bin differs after the round trip" >&2
  exit 1
fi
"$CLI" model_converter --input_path "$OUT/colmap_bin" --output_path "$OUT/back_txt" --output_type TXT
for f in cameras images points3D; do
  if ! diff <(sort "$OUT/ours_txt/$f.txt") <(sort "$OUT/back_txt/$f.txt") > /dev/null; then
    echo "$f.txt differs after the round trip" >&2
    exit 1
  fi
done
echo "cameras/images/points3D.txt: same lines after our TXT -> COLMAP BIN -> our TXT"

echo "== 3. workspace check, source views, depth ranges"
"$CLI" view_selection --workspace_path "$WS" --output_path "$WS/stereo/pair.txt"

echo "== 4. colmap stereo_fusion on the maps we wrote"
colmap stereo_fusion --workspace_path "$WS" --output_path "$WS/fused.ply" \
  --StereoFusion.num_threads 1 --StereoFusion.min_num_pixels 3 > "$OUT/stereo_fusion.log" 2>&1
grep -E "Number of fused points" "$OUT/stereo_fusion.log"
echo "Done: open $WS/fused.ply (e.g. colmap gui, or any PLY viewer)."
