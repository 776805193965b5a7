#!/usr/bin/env bash
# Packs what a GPU machine needs to run this project's CUDA checks and a
# training burst, built here, into one file for the device tool to carry:
#
#   examples/device/make_bundle.sh BUILD_DIR [OUT_DIR]    (OUT_DIR default: .device)
#
# BUILD_DIR must be configured against the GPU machine's own LibTorch version
# (the machine has PyTorch but none of Debian's -dev packages, so nothing is
# compiled there; docs/building.md "A GPU machine"):
#   pip download --no-deps --only-binary=:all: --python-version 3.12 --platform manylinux_2_28_x86_64 \
#     torch==2.11.0 -d W && unzip -q W/torch-*.whl 'torch/*' -d W/site
#   ln -s <venv>/lib/python3.X/site-packages/nvidia W/site/nvidia   # CUDA libraries to link against
#   cmake -G Ninja -S . -B BUILD_DIR -DCMAKE_BUILD_TYPE=Release -DCMAKE_PREFIX_PATH=W/site/torch
#   ninja -C BUILD_DIR colmap-wtmvs wtmvs_wtmvsnet_bench wtmvs_e2e_cuda_device wtmvs_model_runtime
#
# OUT_DIR/bundle.tar.xz holds bin/ (the CLI, the bench, two test programs,
# stripped), lib/ (their shared libraries but LibTorch's, CUDA's and the C
# runtime's; examples/device/bundle_libs.py), textures/ (the texture pool's
# training half at the absolute paths the synthesizer reads, reduced to 384
# as Debian ships them, ~15 MB; never the validation half),
# torch_version (the LibTorch the programs need) and source_dir (the source
# path compiled into them). examples/device/run_device_checks.sh unpacks it.
set -euo pipefail
BUILD=${1:?usage: make_bundle.sh BUILD_DIR [OUT_DIR]}
OUT=${2:-.device}
HERE=$(cd "$(dirname "$0")" && pwd)
ROOT=$(cd "$HERE/../.." && pwd)
CACHE="$BUILD/CMakeCache.txt"
[ -f "$CACHE" ] || { echo "make_bundle: $CACHE missing: not a build folder" >&2; exit 1; }

stage=$(mktemp -d)
trap 'rm -rf "$stage"' EXIT
mkdir -p "$stage/bin" "$stage/lib" "$stage/textures"
for program in plugin/colmap-wtmvs tests/bench/wtmvs_wtmvsnet_bench tests/wtmvs_e2e_cuda_device tests/wtmvs_model_runtime \
    tests/wtmvs_model_cuda_backend; do
  [ -x "$BUILD/$program" ] || { echo "make_bundle: $BUILD/$program not built" >&2; exit 1; }
  strip --strip-unneeded -o "$stage/bin/$(basename "$program")" "$BUILD/$program"
done
python3 "$HERE/bundle_libs.py" "$stage/lib" "$stage"/bin/*

# The LibTorch the programs were linked against: its version.py (a wheel's).
torch_dir=$(sed -n 's/^Torch_DIR:PATH=//p' "$CACHE")
version_py="$torch_dir/../../../version.py"
[ -f "$version_py" ] || { echo "make_bundle: $version_py missing: build against an unpacked torch wheel" >&2; exit 1; }
sed -n "s/^__version__ = '\(.*\)'/\1/p" "$version_py" > "$stage/torch_version"
sed -n 's/^CMAKE_HOME_DIRECTORY:INTERNAL=//p' "$CACHE" > "$stage/source_dir"

# The texture pool's training half, as the synthesizer lists it (path in the
# first column of `synth --Synth.output_type texture_list`).
"$BUILD/plugin/colmap-wtmvs" synth --workspace_path "$stage/pool" --Synth.output_type texture_list \
  --Synth.texture_split train > /dev/null 2>&1
grep -v '^#' "$stage/pool/textures.txt" | cut -f1 > "$stage/textures.txt"
rm -rf "$stage/pool"
count=0
while read -r path; do
  [ -f "$path" ] || continue
  mkdir -p "$stage/textures$(dirname "$path")"
  cp "$path" "$stage/textures$path"
  count=$((count + 1))
done < "$stage/textures.txt"
echo "textures: $count of $(wc -l < "$stage/textures.txt") training-half photographs"

mkdir -p "$OUT"
tar -C "$stage" -cJf "$OUT/bundle.tar.xz" .
echo "$OUT/bundle.tar.xz: $(du -h "$OUT/bundle.tar.xz" | cut -f1), LibTorch $(cat "$stage/torch_version")"
