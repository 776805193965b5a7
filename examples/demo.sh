#!/usr/bin/env bash
# The README's main job, offline on CPU: a synthesized textured scene with
# exact ground truth -> real COLMAP SfM (feature_extractor, exhaustive_matcher,
# mapper, image_undistorter; GPU off) -> colmap-wtmvs dense with the shipped
# weights -> colmap stereo_fusion -> accuracy, completeness and F-score
# against the GT point cloud after aligning the SfM frame onto the GT cameras.
#
#   examples/demo.sh [PATH/TO/colmap-wtmvs] [DEMO_DIR]
#
# Leaves DEMO_DIR/run/dense/fused.ply (open it in `colmap gui` or MeshLab) and
# three-panel previews (image | depth | confidence) in DEMO_DIR/run/dense/stereo/previews/.
set -euo pipefail
HERE="$(cd "$(dirname "$0")" && pwd)"
CLI="${1:-$HERE/../build/plugin/colmap-wtmvs}"
DEMO="${2:-demo}"
start=$(date +%s)

echo "== 1. Synthesize a 16-view 480x384 scene with ground truth (held-out seed 5010)"
if [ ! -f "$DEMO/gt/gt/points.ply" ]; then
  rm -rf "$DEMO/gt"
  "$CLI" synth --workspace_path "$DEMO/gt" --Synth.seed 5010 --Synth.num_images 16 \
    --Synth.width 480 --Synth.height 384 --Synth.arc_deg 80
fi

echo "== 2-4. COLMAP SfM on the images alone, undistortion, WT-MVSNet dense, colmap stereo_fusion"
"$CLI" pipeline --image_path "$DEMO/gt/images" --workspace_path "$DEMO/run" \
  --Pipeline.camera_model SIMPLE_PINHOLE --WTMVS.write_previews 1 --WTMVS.fusion colmap

echo "== 5. Scores against the GT point cloud (SfM frame aligned onto the GT cameras)"
for tau in 0.004 0.01; do
  echo "-- tau = $tau x scene depth"
  "$CLI" eval --workspace_path "$DEMO/run/dense" --eval_type points --input_path "$DEMO/run/dense/fused.ply" \
    --gt_path "$DEMO/gt/gt/points.ply" --Eval.alignment cameras_icp --Eval.gt_sparse_path "$DEMO/gt/sparse" \
    --Eval.tau_rel "$tau" 2>&1 | grep -v "^I[0-9]"
done
echo "== Done in $(( $(date +%s) - start )) s: $DEMO/run/dense/fused.ply, previews in $DEMO/run/dense/stereo/previews/"
