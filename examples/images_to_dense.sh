#!/usr/bin/env bash
# Your own photos to a fused point cloud (and a Poisson mesh) on CPU:
# COLMAP SfM + undistortion, then WT-MVSNet dense with the shipped weights.
#
#   examples/images_to_dense.sh IMAGE_FOLDER WORKSPACE [more colmap-wtmvs dense options]
#
# Results: WORKSPACE/dense/fused.ply, WORKSPACE/dense/meshed-poisson.ply,
# previews in WORKSPACE/dense/stereo/previews/. Rerunning resumes.
set -euo pipefail
HERE="$(cd "$(dirname "$0")" && pwd)"
CLI="${CLI:-$(command -v colmap-wtmvs || echo "$HERE/../build/plugin/colmap-wtmvs")}"
IMAGES="${1:?image folder}"
WS="${2:?workspace}"
shift 2
"$CLI" pipeline --image_path "$IMAGES" --workspace_path "$WS" --WTMVS.max_image_size 1152 \
  --WTMVS.write_previews 1 --WTMVS.poisson_mesh 1 "$@"
