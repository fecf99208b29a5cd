#!/usr/bin/env bash
# Prints docs/benchmarks.md's table of `cellmarch info` figures: time, peak memory and
# active cells of the holey sphere at the given resolutions (default 128 512 2048).
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -q -p cellmarch-app
echo "| res | wall time | peak memory | stored coefficients (bytes) | exact active (share) | sampled s=4 | active store (bytes) |"
echo "|---|---|---|---|---|---|---|"
for res in "${@:-128 512 2048}"; do
  for r in $res; do
    out=$(mktemp) && log=$(mktemp)
    /usr/bin/time -v target/release/cellmarch info --scene holey-sphere --res "$r" --json >"$out" 2>"$log"
    python3 - "$r" "$out" "$log" <<'PY'
import json, re, sys
r, out, log = sys.argv[1:]
d = json.load(open(out)); t = open(log).read()
wall = re.search(r"Elapsed \(wall clock\) time \(h:mm:ss or m:ss\): (\S+)", t).group(1)
rss = int(re.search(r"Maximum resident set size \(kbytes\): (\d+)", t).group(1)) / 1e6
e, s = d["exact"], d["sampled"]
print(f"| {r}^3 | {wall} | {rss:.2f} GB | {d['stored_coefficients']:,} ({d['coefficient_bytes']/1e6:,.0f} MB) "
      f"| {e['active_cells']:,} ({100*e['ratio']:.2f} %) | {s['active_cells']:,} | {e['total_bytes']/1e6:,.0f} MB |")
PY
    rm -f "$out" "$log"
  done
done
