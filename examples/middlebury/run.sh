#!/usr/bin/env bash
# WT-MVSNet on a Middlebury pair (2 views), scored against its GT disparity:
#   examples/middlebury/run.sh [colmap-wtmvs] [WORK_DIR] [extra dense options]
# WTMVS_PAIR=motorcycle (2014, python3-skimage; default) or aloe (2006, opencv-doc).
set -euo pipefail
HERE="$(cd "$(dirname "$0")" && pwd)"
CLI="${1:-$HERE/../../build/plugin/colmap-wtmvs}"
WORK="${2:-middlebury-motorcycle}"
shift $(( $# < 2 ? $# : 2 ))
PAIR="${WTMVS_PAIR:-motorcycle}"
/usr/bin/python3 "$HERE/stereo_pair.py" make "$WORK" "$PAIR"
"$CLI" dense --workspace_path "$WORK" --WTMVS.num_src_images 1 --WTMVS.fusion none \
  --WTMVS.min_confidence 0 --WTMVS.filter_min_num_consistent 1 "$@"
/usr/bin/python3 "$HERE/stereo_pair.py" score "$WORK" photometric "$PAIR"
