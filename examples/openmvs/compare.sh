#!/usr/bin/env bash
# colmap-wtmvs against OpenMVS's DensifyPointCloud (the CPU peer) on one COLMAP
# dense workspace, side by side: CPU-seconds (user + sys) and peak RSS of the
# dense stage from GNU time, fused points, and, where the workspace has the
# synthesizer's exact GT cloud (WS/gt/points.ply), precision / recall / F-score
# of both clouds at 0.2 % and 0.4 % of the median scene depth (`eval
# --eval_type points`, the same scorer for both).
#
#   examples/openmvs/compare.sh COLMAP_WTMVS OPENMVS_BIN_DIR WORKSPACE OUT_DIR [threads]
#
# OPENMVS_BIN_DIR holds InterfaceCOLMAP and DensifyPointCloud, built from
# OpenMVS's public source for measurement only (docs/benchmarks.md "OpenMVS
# side by side" has the build); nothing of OpenMVS is part of this project.
# Both run with their defaults: `colmap-wtmvs dense` (shipped weights,
# geometric filter, `colmap stereo_fusion` with the dense preset) and
# DensifyPointCloud (PatchMatch at the images' size: its resolution level 1
# stops at --min-resolution 640; fusion over >= 3 agreeing views; only its
# process priority raised from "below normal" to normal, as ours). The
# workspace is not modified: both write under OUT_DIR.
set -euo pipefail
CLI="${1:?colmap-wtmvs}"
OMVS="${2:?OpenMVS bin dir}"
WS="$(cd "${3:?workspace}" && pwd)"
OUT="${4:?out dir}"
THREADS="${5:-2}"
for tool in InterfaceCOLMAP DensifyPointCloud; do
  [ -x "$OMVS/$tool" ] || { echo "no $tool in $OMVS" >&2; exit 2; }
done
[ -d "$WS/images" ] && [ -d "$WS/sparse" ] || { echo "$WS: not a dense workspace (images/, sparse/)" >&2; exit 2; }
mkdir -p "$OUT"
OUT="$(cd "$OUT" && pwd)"
NUM=$(find "$WS/images" -maxdepth 1 -type f | wc -l)

# --- OpenMVS: import the COLMAP model, densify
MV="$OUT/openmvs"
rm -rf "$MV" && mkdir -p "$MV"
"$OMVS/InterfaceCOLMAP" -w "$MV" -i "$WS" -o "$MV/scene.mvs" --image-folder "$WS/images" > "$MV/interface.log" 2>&1
/usr/bin/time -f "%U %S %e %M" -o "$MV/time" "$OMVS/DensifyPointCloud" -w "$MV" "$MV/scene.mvs" \
  -o "$MV/dense.mvs" --max-threads "$THREADS" --process-priority 0 > "$MV/densify.log" 2>&1
OMVS_PLY="$MV/dense.ply"

# --- colmap-wtmvs: dense on a copy of the workspace (images linked)
WT="$OUT/wtmvs"
rm -rf "$WT" && mkdir -p "$WT/stereo"
ln -s "$WS/images" "$WT/images"
cp -r "$WS/sparse" "$WT/sparse"
cp "$WS"/stereo/*.cfg "$WT/stereo/" 2>/dev/null || true
/usr/bin/time -f "%U %S %e %M" -o "$WT/time" "$CLI" dense --workspace_path "$WT" --WTMVS.num_threads "$THREADS" \
  > "$WT/dense.log" 2>&1
WT_PLY="$WT/fused.ply"

points() { head -c 600 "$1" | grep -a -m1 'element vertex' | awk '{print $3}'; }
# "precision recall F" of a cloud at tau_rel TAU against WS/gt/points.ply.
prf() {  # PLY TAU
  "$CLI" eval --eval_type points --workspace_path "$WS" --input_path "$1" --Eval.tau_rel "$2" 2>&1 |
    sed -n 's/^precision \([0-9.]*\)%.*recall \([0-9.]*\)%.*F-score \([0-9.]*\)%.*/\1 \2 \3/p'
}
row() {  # LABEL PLY TIMEFILE
  local user sys wall kb p2 r2 f2 p4 r4 f4
  read -r user sys wall kb < "$3"
  local cpu
  cpu=$(awk -v u="$user" -v s="$sys" 'BEGIN{printf "%.0f", u + s}')
  local per_view
  per_view=$(awk -v c="$cpu" -v n="$NUM" 'BEGIN{printf "%.1f", c / n}')
  if [ -f "$WS/gt/points.ply" ]; then
    read -r p2 r2 f2 < <(prf "$2" 0.002)
    read -r p4 r4 f4 < <(prf "$2" 0.004)
    echo "| $1 | $cpu ($per_view) | $wall | $((kb / 1024)) | $(points "$2") | $p2 / $r2 / **$f2** | $p4 / $r4 / **$f4** |"
  else
    echo "| $1 | $cpu ($per_view) | $wall | $((kb / 1024)) | $(points "$2") | – | – |"
  fi
}
echo "workspace: $WS ($NUM images), $THREADS threads"
echo "| dense stage | CPU-s (per view) | wall s | peak MB | fused points | P / R / F @ 0.2 % | P / R / F @ 0.4 % |"
echo "|---|---|---|---|---|---|---|"
row "OpenMVS DensifyPointCloud (defaults)" "$OMVS_PLY" "$MV/time"
row "colmap-wtmvs dense (defaults)" "$WT_PLY" "$WT/time"
