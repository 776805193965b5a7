#!/usr/bin/env bash
# colmap-wtmvs quick start. Each command installs what is missing (Debian
# packages, the PyPI torch wheel in .venv), configures and builds, then:
#
#   ./quickstart.sh demo     run the main job on the bundled default scene
#   ./quickstart.sh test     build both LibTorch variants, fuzz-smoke the
#                            parsers, run the whole CTest suite
#   ./quickstart.sh build    only install and build (build/)
#
# Environment:
#   WTMVS_TORCH=wheel|debian   LibTorch source (default: wheel when a CUDA
#                              toolkit is installed, as the wheel's CMake
#                              config needs one; otherwise debian)
#   WTMVS_TORCH_VERSION        wheel version (default 2.15.0)
#   WTMVS_JOBS                 parallel build jobs (default: nproc)
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
cd "$ROOT"
JOBS="${WTMVS_JOBS:-$(nproc)}"
TORCH_VERSION="${WTMVS_TORCH_VERSION:-2.15.0}"
VENV="$ROOT/.venv"
export PATH="/usr/local/cuda/bin:$PATH"

log() { printf '\n== %s\n' "$*"; }

APT_PACKAGES=(
  build-essential cmake ninja-build ccache pkg-config git
  colmap
  libopencv-dev libeigen3-dev libboost-program-options-dev libgoogle-glog-dev libgflags-dev
  libgtest-dev libgmock-dev libnanoflann-dev
  libtorch-dev libopenblas0-openmp libtcmalloc-minimal4
  python3-venv python3-torch python3-skimage clang libclang-rt-14-dev
)
# Only for `test`: the texture pool's photographs (training recipe v1, the
# out-of-distribution test scene) and the Middlebury Aloe pair.
APT_TEST_PACKAGES=(opencv-doc mate-backgrounds lomiri-wallpapers-16.04)

install_apt() {
  local missing=()
  for p in "${APT_PACKAGES[@]}" "$@"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
  if ((${#missing[@]})); then
    log "Installing Debian packages: ${missing[*]}"
    local sudo=""
    [ "$(id -u)" -eq 0 ] || sudo="sudo"
    $sudo apt-get update -q
    DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -q --no-install-recommends "${missing[@]}"
  fi
  # LibTorch from Debian runs 2x faster on OpenBLAS (OpenMP build) than on the
  # ATLAS that colmap pulls in; never the pthread build (it fights OpenMP).
  local ob=/usr/lib/x86_64-linux-gnu/openblas-openmp
  if [ -e "$ob/libblas.so.3" ] && [ "$(id -u)" -eq 0 ]; then
    update-alternatives --set libblas.so.3-x86_64-linux-gnu "$ob/libblas.so.3" >/dev/null 2>&1 || true
    update-alternatives --set liblapack.so.3-x86_64-linux-gnu "$ob/liblapack.so.3" >/dev/null 2>&1 || true
  fi
}

torch_source() {
  if [ -n "${WTMVS_TORCH:-}" ]; then echo "$WTMVS_TORCH"; return; fi
  if command -v nvcc >/dev/null 2>&1; then echo wheel; else echo debian; fi
}

install_wheel() {
  if [ ! -x "$VENV/bin/python" ]; then
    log "Creating $VENV"
    /usr/bin/python3 -m venv "$VENV"
  fi
  if ! "$VENV/bin/python" -c "import torch, sys; sys.exit(torch.__version__.split('+')[0] != '$TORCH_VERSION')" 2>/dev/null; then
    log "Installing torch==$TORCH_VERSION from PyPI into $VENV"
    "$VENV/bin/pip" install -q --disable-pip-version-check "torch==$TORCH_VERSION"
  fi
}

# configure_and_build BUILD_DIR TORCH_SOURCE [extra cmake args...]
# (WTMVS_BUILD_TARGET: build only that target; default all)
configure_and_build() {
  local dir="$1" source="$2"
  shift 2
  local args=(-G Ninja -DCMAKE_BUILD_TYPE=Release)
  command -v ccache >/dev/null 2>&1 && args+=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
  case "$source" in
    wheel)
      install_wheel
      local site
      site="$("$VENV/bin/python" -c 'import torch, os; print(os.path.dirname(torch.__file__))' 2>/dev/null)"
      args+=(-DCMAKE_PREFIX_PATH="$site" -DTorch_DIR="$site/share/cmake/Torch")
      ;;
    debian) args+=(-DTorch_DIR=/usr/lib/x86_64-linux-gnu/cmake/Torch) ;;
    *) echo "WTMVS_TORCH must be wheel or debian, got '$source'" >&2; exit 2 ;;
  esac
  log "Configuring $dir (LibTorch: $source)"
  cmake -S "$ROOT" -B "$dir" "${args[@]}" "$@" > "$dir.configure.log" 2>&1 || {
    cat "$dir.configure.log"; exit 1; }
  grep -E "LibTorch" "$dir.configure.log" || true
  log "Building $dir${WTMVS_BUILD_TARGET:+ (target $WTMVS_BUILD_TARGET)}"
  cmake --build "$dir" -j "$JOBS" ${WTMVS_BUILD_TARGET:+--target "$WTMVS_BUILD_TARGET"}
}

# build_default [extra apt packages...]
build_default() {
  install_apt "$@"
  configure_and_build "$ROOT/build" "$(torch_source)"
}

fuzz_smoke() {
  if ! command -v clang++ >/dev/null 2>&1; then
    log "clang++ not found: libFuzzer smoke skipped (the replay tests still run in CTest)"
    return
  fi
  log "libFuzzer smoke (clang, ASan+UBSan, 10 s per parser)"
  CXX=clang++ cmake -S "$ROOT" -B "$ROOT/build-fuzz" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DWTMVS_BUILD_FUZZERS=ON > "$ROOT/build-fuzz.configure.log" 2>&1 || {
    cat "$ROOT/build-fuzz.configure.log"; exit 1; }
  cmake --build "$ROOT/build-fuzz" -j "$JOBS"
  for f in "$ROOT"/build-fuzz/tests/fuzz/wtmvs_*_fuzzer; do
    mkdir -p "$ROOT/build-fuzz/corpus/$(basename "$f")"
    "${f%_fuzzer}_fuzz_seeds" "$ROOT/build-fuzz/corpus/$(basename "$f")"  # start from the target's valid inputs
    "$f" -max_total_time=10 -rss_limit_mb=2048 "$ROOT/build-fuzz/corpus/$(basename "$f")" \
      > "$f.log" 2>&1 || { tail -50 "$f.log"; exit 1; }
    echo "$(basename "$f"): $(grep -Eo 'Done [0-9]+ runs' "$f.log" || echo ok)"
  done
}

case "${1:-}" in
  build)
    build_default
    ;;
  demo)
    # Only the CLI the demo runs (tests, benchmarks and fuzzers are for `test`).
    WTMVS_BUILD_TARGET=colmap-wtmvs build_default
    "$ROOT/examples/demo.sh" "$ROOT/build/plugin/colmap-wtmvs" "$ROOT/demo"
    ;;
  test)
    start=$(date +%s)
    build_default "${APT_TEST_PACKAGES[@]}"
    # Both LibTorch variants must compile; the default one runs the tests.
    if [ "$(torch_source)" = wheel ]; then
      # The libraries and the CLI only (their compatibility with LibTorch 1.13):
      # the tests are built and run once, above, which keeps CI within its time.
      WTMVS_BUILD_TARGET=colmap-wtmvs configure_and_build "$ROOT/build-debian" debian
    fi
    fuzz_smoke
    log "Set-up and builds took $(( $(date +%s) - start )) s; CTest ($(torch_source) LibTorch)"
    export WTMVS_REQUIRE_TOOLS=1
    cd "$ROOT/build"
    ctest -j "$JOBS" --output-on-failure --timeout 900
    ;;
  *)
    sed -n '2,17p' "$0"
    exit 2
    ;;
esac
