#!/usr/bin/env bash
# scripts/device-check.sh OUT_DIR: the checks for a machine with a real GPU, in
# one run. Prints the adapter, runs the GPU tests (which must run on the GPU:
# CELLMARCH_REQUIRE_GPU=1), then the traversal against the raster path at the
# paper's 1440x1440 (`cargo bench --bench render`'s traversal table, the holey
# sphere at 128^3 to 2048^3), `cargo bench --bench seeing` (what colouring and
# anti-aliasing cost at the same size), then the paper bench at 1440x1440 on the holey
# sphere, Venus and Armadillo (its rows include the traversal; as much of its
# `full` profile as fits in about 8 minutes on a desktop-class GPU), and writes
# the bench's report, CSV and plots, the adapter and the test logs to OUT_DIR.
#
# CELLMARCH_DEVICE_PROFILE=short runs a small bench instead (the holey sphere
# at 16^3 and 32^3, 128x128): minutes on lavapipe, to try the script without a
# GPU. The machine needs what `bash scripts/test.sh` needs; a machine without
# the crates registry needs `cargo fetch` run beforehand.
set -euo pipefail
if [ $# -ne 1 ]; then
  echo "usage: scripts/device-check.sh OUT_DIR" >&2
  exit 2
fi
mkdir -p "$1"
out=$(cd "$1" && pwd)
cd "$(dirname "$0")/.."
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-/tmp}"
export WGPU_BACKEND="${WGPU_BACKEND:-vulkan}"
export CELLMARCH_REQUIRE_GPU=1
profile="${CELLMARCH_DEVICE_PROFILE:-full}"
case "$profile" in
  full | short) ;;
  *)
    echo "CELLMARCH_DEVICE_PROFILE=$profile: expected full or short" >&2
    exit 2
    ;;
esac
started=$(date +%s)
stamp() { echo "== $1 ($(( $(date +%s) - started )) s)"; }

stamp "adapter"
cargo build --release --quiet -p cellmarch-app
bin="${CARGO_TARGET_DIR:-target}/release/cellmarch"
if command -v nvidia-smi >/dev/null 2>&1; then
  nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv | tee "$out/nvidia-smi.csv"
fi
size=1440x1440 frames=20
[ "$profile" = short ] && size=256x256 frames=3
"$bin" render --renderer gpu --scene holey-sphere --res 128 --size "$size" --method exact --frames "$frames" \
  -o "$out/holey-sphere.png" --stats "$out/adapter.json" 2>&1 | tee "$out/adapter.txt"

stamp "GPU tests"
{
  cargo test -p cellmarch-render --tests
  cargo test -p cellmarch --test library --test compositing
  cargo test -p cellmarch-app
} 2>&1 | tee "$out/gpu-tests.txt"

stamp "traversal against raster ($profile)"
if [ "$profile" = short ]; then
  walk_res=32,64 walk_size=256
else
  walk_res=128,512,1024,2048 walk_size=1440
fi
CELLMARCH_BENCH_RES=32 CELLMARCH_BENCH_SIZE=256 CELLMARCH_BENCH_FRAMES="$frames" \
  CELLMARCH_BENCH_WALK_RES="$walk_res" CELLMARCH_BENCH_WALK_SIZE="$walk_size" \
  cargo bench --bench render 2>&1 | tee "$out/traversal-bench.txt"
grep -q "^| ${walk_res##*,}^3 " "$out/traversal-bench.txt"

stamp "colouring and anti-aliasing ($profile)"
CELLMARCH_BENCH_SEEING_SIZE="${walk_size}" CELLMARCH_BENCH_FRAMES="$frames" \
  cargo bench --bench seeing 2>&1 | tee "$out/seeing-bench.txt"
grep -q "^| GPU traversal" "$out/seeing-bench.txt"

stamp "paper bench ($profile)"
export CELLMARCH_BENCH_OUT="$out/paper-bench"
if [ "$profile" = short ]; then
  export CELLMARCH_BENCH=quick CELLMARCH_BENCH_SCENES=holey-sphere CELLMARCH_BENCH_RES=16,32 \
    CELLMARCH_BENCH_SIZE=128 CELLMARCH_BENCH_SWEEP=50,500 CELLMARCH_BENCH_FRAMES=1 CELLMARCH_BENCH_BUDGET=0.5
else
  export CELLMARCH_BENCH=full CELLMARCH_BENCH_SIZE=1440 CELLMARCH_BENCH_SWEEP_SCENES=1 \
    CELLMARCH_BENCH_FRAMES="${CELLMARCH_BENCH_FRAMES:-10}" CELLMARCH_BENCH_BUDGET="${CELLMARCH_BENCH_BUDGET:-3}"
fi
cargo bench --bench paper 2>&1 | tee "$out/paper-bench.txt"
test -s "$out/paper-bench/report.md"
stamp "done: $out"
ls -l "$out" "$out/paper-bench"
