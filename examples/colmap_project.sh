#!/usr/bin/env bash
# An existing COLMAP project (images + sparse/0): undistort, then run COLMAP's
# own run-colmap-geometric.sh with its patch_match_stereo line swapped for
# colmap-wtmvs dense. stereo_fusion, poisson_mesher and delaunay_mesher run
# unchanged on our maps.
#
#   examples/colmap_project.sh IMAGE_FOLDER SPARSE_MODEL OUTPUT_DENSE_FOLDER
set -euo pipefail
HERE="$(cd "$(dirname "$0")" && pwd)"
CLI="${CLI:-$(command -v colmap-wtmvs || echo "$HERE/../build/plugin/colmap-wtmvs")}"
IMAGES="${1:?image folder}"
SPARSE="${2:?sparse model folder}"
DENSE="${3:?output dense folder}"
colmap image_undistorter --image_path "$IMAGES" --input_path "$SPARSE" --output_path "$DENSE" --output_type COLMAP
script="$DENSE/run-colmap-geometric.sh"
[ -f "$script" ] || { echo "$script: not written by image_undistorter" >&2; exit 1; }
# The one-line swap: COLMAP writes "$COLMAP_EXE_PATH/colmap patch_match_stereo \ ..." continued lines.
awk -v cli="$CLI" '
  /patch_match_stereo/ { print cli " dense --workspace_path . --WTMVS.fusion none"; skip = /\\$/; next }
  skip { skip = /\\$/; next }
  { print }' "$script" > "$script.wtmvs"
chmod +x "$script.wtmvs"
# The script has no `set -e`; its status is delaunay_mesher's, which Debian's
# COLMAP (built without CGAL) cannot run. Judge by the outputs instead.
( cd "$DENSE" && COLMAP_EXE_PATH="$(dirname "$(command -v colmap)")" bash ./run-colmap-geometric.sh.wtmvs ) || true
[ -s "$DENSE/fused.ply" ] || { echo "stereo_fusion wrote no $DENSE/fused.ply" >&2; exit 1; }
echo "fused: $DENSE/fused.ply"
for mesh in meshed-poisson meshed-delaunay; do
  if [ -s "$DENSE/$mesh.ply" ]; then echo "mesh: $DENSE/$mesh.ply"; else echo "no $mesh.ply (see the log above)"; fi
done
