#!/usr/bin/env bash
# colmap-wtmvs on the real Middlebury templeSparseRing capture (16 views, GT
# cameras, no GT geometry), two ways, each scored by make_workspace.py score:
#   gt:  the GT cameras, sparse points from COLMAP's feature_extractor +
#        exhaustive_matcher + point_triangulator, image_undistorter, dense,
#        colmap stereo_fusion (in-box shares measured in the data set's frame);
#   sfm: `colmap-wtmvs pipeline` from the images alone (COLMAP's CPU SfM).
#
#   examples/temple/run.sh COLMAP_WTMVS WORK_DIR [extra dense options...]
# (pass --WTMVS.overwrite 1 to recompute maps of an earlier run)
# Data: ../shared/data/middlebury-templeSparseRing (WTMVS_TEMPLE_DATA overrides).
set -euo pipefail
HERE="$(cd "$(dirname "$0")" && pwd)"
CLI="${1:?colmap-wtmvs}"
WORK="${2:?work folder}"
shift 2
DATA="${WTMVS_TEMPLE_DATA:-$HERE/../../../shared/data/middlebury-templeSparseRing}"
[ -f "$DATA/templeSR_par.txt" ] || { echo "no templeSR_par.txt in $DATA" >&2; exit 2; }
mkdir -p "$WORK/images"
cp "$DATA"/templeSR*.png "$WORK/images/"

# --- gt: GT cameras + triangulated points
GT="$WORK/gt"
if [ ! -f "$GT/dense/sparse/images.bin" ]; then
  rm -rf "$GT" && mkdir -p "$GT"
  colmap feature_extractor --database_path "$GT/db.db" --image_path "$WORK/images" \
    --ImageReader.camera_model PINHOLE --SiftExtraction.use_gpu 0 > "$GT/colmap.log" 2>&1
  colmap exhaustive_matcher --database_path "$GT/db.db" --SiftMatching.use_gpu 0 >> "$GT/colmap.log" 2>&1
  /usr/bin/python3 "$HERE/make_workspace.py" model "$DATA" "$GT" "$GT/db.db"
  mkdir -p "$GT/sparse"
  colmap point_triangulator --database_path "$GT/db.db" --image_path "$WORK/images" \
    --input_path "$GT/sparse_gt" --output_path "$GT/sparse" >> "$GT/colmap.log" 2>&1
  colmap image_undistorter --image_path "$WORK/images" --input_path "$GT/sparse" \
    --output_path "$GT/dense" >> "$GT/colmap.log" 2>&1
fi
"$CLI" dense --workspace_path "$GT/dense" "$@" > "$GT/dense.log" 2>&1
/usr/bin/python3 "$HERE/make_workspace.py" score "$GT/dense" | sed 's/^/gt   /'

# --- sfm: the whole pipeline from the images alone
SFM="$WORK/sfm"
"$CLI" pipeline --image_path "$WORK/images" --workspace_path "$SFM" "$@" > "$WORK/sfm.log" 2>&1 || {
  tail -20 "$WORK/sfm.log" >&2; exit 1; }
/usr/bin/python3 "$HERE/make_workspace.py" score "$SFM/dense" sfm | sed 's/^/sfm  /'
