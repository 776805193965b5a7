#!/usr/bin/env bash
# Validation of a checkpoint, in and out of the training distribution, as one
# table (WORK/table.md) and a preview montage (WORK/montage.png: per
# synthesized scene its middle view, image | depth | confidence | error).
#
#   examples/validate_model.sh PATH/TO/colmap-wtmvs CHECKPOINT WORK_DIR [threads]
#
# Environment: WTMVS_VALIDATE_REAL=0 skips the temple ring (COLMAP SfM, the
# slowest part); WTMVS_VALIDATE_SETS="indist ring ..." picks synthesized sets ("" none);
# WTMVS_VALIDATE_PAIRS="motorcycle aloe" (default) picks the stereo pairs, ""
# none; WTMVS_VALIDATE_DENSE_ARGS adds options to every `dense` run (e.g.
# "--WTMVS.adapt_steps 100" for per-scene adaptation).
#
# Every row runs `dense` with the checkpoint, no confidence filter
# (--WTMVS.min_confidence 0: the network's depth at every pixel) and the
# default geometric filter, then `eval`:
#   photometric "<1 %": share of GT pixels within 1 % of the image's depth
#   range (sparse points, COLMAP's rule); mae/range; geometric coverage and
#   "<1 %" of the filtered maps.
# Synthesized sets (none is a training seed, texture or layout of recipe v0):
#   indist    the recipe-v0 kind: object scenes, 12 views on a 70-degree arc,
#             basic appearance, seeds 5000-5003 (the v0 model card's protocol)
#   ring      the same kind on a 360-degree ring: 20 views, 18 deg apart
#             (seed 5200), basic appearance
#   ring_val  the ring with rich appearance from the texture pool's held-out
#             half (photographs never rendered into training data)
#   walk_val  a walk past terrain and buildings, held-out textures, sky
#   walks_val four more walks like walk_val (seeds 5204-5207): one walk's
#             figure is mostly its largest uniform face
#   clutter_val  recipe-v1-like scenes (seeds 5202, 5203; random rigs) with
#             held-out textures
# Real images:
#   Middlebury 2014 Motorcycle and 2006 Aloe (examples/middlebury): bad-1,
#   bad-2 (missing pixels count as bad), abs-rel, within 1 % of the depth,
#   of the photometric map and of the geometric (filtered) map;
#   the temple ring (examples/temple): object coverage, in-box share and
#   fused points, from GT cameras and through `pipeline`.
set -euo pipefail
HERE="$(cd "$(dirname "$0")" && pwd)"
CLI="${1:?colmap-wtmvs}"
CKPT="$(realpath "${2:?checkpoint}")"
WORK="${3:?work folder}"
THREADS="${4:-0}"
SETS="${WTMVS_VALIDATE_SETS-indist ring ring_val walk_val walks_val clutter_val}"
mkdir -p "$WORK"
TABLE="$WORK/table.md"
# shellcheck disable=SC2206
DENSE=(--WTMVS.checkpoint "$CKPT" --WTMVS.overwrite 1 --WTMVS.num_threads "$THREADS" ${WTMVS_VALIDATE_DENSE_ARGS:-})

# synth_args SET SEED -> the synth options of one scene of SET
synth_args() {
  local base=(--Synth.seed "$2" --Synth.width 320 --Synth.height 256)
  case "$1" in
    indist) echo "${base[@]} --Synth.num_images 12 --Synth.arc_deg 70" ;;
    ring) echo "${base[@]} --Synth.num_images 20 --Synth.arc_deg 360" ;;
    ring_val) echo "${base[@]} --Synth.num_images 20 --Synth.arc_deg 360 --Synth.appearance rich --Synth.texture_split val" ;;
    walk_val | walks_val) echo "${base[@]} --Synth.num_images 12 --Synth.scene_type walk --Synth.appearance rich --Synth.texture_split val" ;;
    clutter_val) echo "${base[@]} --Synth.num_images 12 --Synth.scene_type clutter --Synth.appearance photo --Synth.texture_split val" ;;
    *) echo "unknown set $1" >&2; exit 2 ;;
  esac
}
seeds() {
  case "$1" in
    indist) echo 5000 5001 5002 5003 ;;
    ring | ring_val) echo 5200 ;;
    walk_val) echo 5201 ;;
    walks_val) echo 5204 5205 5206 5207 ;;
    clutter_val) echo 5202 5203 ;;
  esac
}

# mean_row FILE: pixel-weighted means are close to plain means (equal-size
# images); columns of eval's "mean" line: coverage abs_rel mae/rng <0.5 <1 <2.
mean_cols() { awk '{ n++; for (i = 2; i <= NF; i++) { gsub("%", "", $i); s[i] += $i } }
  END { if (n) printf "%.1f %.5f %.5f %.1f %.1f %.1f", s[2]/n, s[3]/n, s[4]/n, s[5]/n, s[6]/n, s[7]/n }' "$1"; }

echo "| set | views | photometric <1 % | photometric mae/range | geometric coverage | geometric <1 % |" > "$TABLE"
echo "|---|---|---|---|---|---|" >> "$TABLE"
montage=()
for set in $SETS; do
  : > "$WORK/$set.photometric" && : > "$WORK/$set.geometric"
  for seed in $(seeds "$set"); do
    ws="$WORK/${set}_$seed"
    if [ ! -f "$ws/gt/points.ply" ]; then
      # shellcheck disable=SC2046
      "$CLI" synth --workspace_path "$ws" $(synth_args "$set" "$seed") > "$ws.synth.log" 2>&1
    fi
    "$CLI" dense --workspace_path "$ws" "${DENSE[@]}" --WTMVS.fusion none --WTMVS.min_confidence 0 \
      > "$ws.dense.log" 2>&1
    "$CLI" eval --workspace_path "$ws" --input_type photometric 2>/dev/null | grep "^mean" >> "$WORK/$set.photometric"
    "$CLI" eval --workspace_path "$ws" --input_type geometric 2>/dev/null | grep "^mean" >> "$WORK/$set.geometric"
    montage+=("$ws")
  done
  read -r _ _ p_mae _ p_1 _ <<< "$(mean_cols "$WORK/$set.photometric")"
  read -r g_cov _ _ _ g_1 _ <<< "$(mean_cols "$WORK/$set.geometric")"
  views=$(ls "$ws/images" | wc -l)
  echo "| $set | $views | $p_1 % | $p_mae | $g_cov % | $g_1 % |" >> "$TABLE"
done
[ ${#montage[@]} -eq 0 ] || /usr/bin/python3 "$HERE/ood/montage.py" "$WORK/montage.png" "${montage[@]}" > /dev/null

echo >> "$TABLE"
echo "| real pair | map | bad-1 px | bad-2 px | abs-rel | within 1 % of depth |" >> "$TABLE"
echo "|---|---|---|---|---|---|" >> "$TABLE"
score_row() {  # pair map "abs_rel=.. bad1=.. bad2=.. within1=.."
  echo "$3" | tr ' ' '\n' | awk -F= -v pair="$1" -v map="$2" '{ v[$1] = $2 }
    END { printf "| %s | %s | %.1f %% | %.1f %% | %.3f | %.1f %% |\n", pair, map, 100 * v["bad1"], 100 * v["bad2"],
          v["abs_rel"], 100 * v["within1"] }' >> "$TABLE"
}
for pair in ${WTMVS_VALIDATE_PAIRS-motorcycle aloe}; do
  out="$(WTMVS_PAIR=$pair "$HERE/middlebury/run.sh" "$CLI" "$WORK/$pair" "${DENSE[@]}" 2>/dev/null | tail -1)"
  score_row "$pair" photometric "$out"
  score_row "$pair" geometric \
    "$(/usr/bin/python3 "$HERE/middlebury/stereo_pair.py" score "$WORK/$pair" geometric "$pair" | tail -1)"
done

if [ "${WTMVS_VALIDATE_REAL:-1}" != 0 ]; then
  echo >> "$TABLE"
  echo '```' >> "$TABLE"
  "$HERE/temple/run.sh" "$CLI" "$WORK/temple" "${DENSE[@]}" | grep -E "^(gt|sfm) " | grep -v temple_score >> "$TABLE"
  echo '```' >> "$TABLE"
fi
cat "$TABLE"
echo "montage: $WORK/montage.png"
