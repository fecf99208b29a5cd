#!/usr/bin/env bash
# Prints the table of scan fitting figures in docs/benchmarks.md (`distance` path): wall time,
# peak memory, stored coefficients and the vertex-to-surface distances, for the
# scans in ../shared/data (or $CELLMARCH_SHARED/data) at the given resolutions
# (default 64 128 256 512 1024).
set -euo pipefail
cd "$(dirname "$0")/.."
data="${CELLMARCH_SHARED:-../shared}/data"
cargo build --release -q -p cellmarch-app
echo "| scan | res | wall time | peak memory | coefficient bricks (bytes) | vertices: median / p99 distance (cells) |"
echo "|---|---|---|---|---|---|"
for scan in venus.ply armadillo.obj bunny.ply; do
  for r in ${@:-64 128 256 512 1024}; do
    out=$(mktemp) && log=$(mktemp) && field=$(mktemp --suffix=.cmf)
    /usr/bin/time -v target/release/cellmarch fit "$data/$scan" --fit distance --res "$r" -o "$field" >"$out" 2>"$log"
    python3 - "$scan" "$r" "$out" "$log" <<'PY'
import re, sys
scan, r, out, log = sys.argv[1:]
o = open(out).read(); t = open(log).read()
wall = re.search(r"Elapsed \(wall clock\) time \(h:mm:ss or m:ss\): (\S+)", t).group(1)
rss = int(re.search(r"Maximum resident set size \(kbytes\): (\d+)", t).group(1)) / 1e6
med, p99 = re.search(r"median (\S+) cells, 99th percentile (\S+),", o).groups()
bricks, nbytes = re.search(r"\((\d+) coefficient bricks, (\d+) bytes", o).groups()
print(f"| {scan} | {r}^3 | {wall} | {rss:.2f} GB | {int(bricks):,} ({int(nbytes)/1e6:,.0f} MB) | {med} / {p99} |", flush=True)
PY
    rm -f "$out" "$log" "$field"
  done
done
