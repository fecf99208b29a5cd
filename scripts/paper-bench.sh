#!/usr/bin/env bash
# Runs `cargo bench --bench paper` (profile by CELLMARCH_BENCH, quick by default on
# lavapipe), copies its report into docs/paper-bench/ and its tables into
# docs/benchmarks.md, which links the report.
set -euo pipefail
cd "$(dirname "$0")/.."
export WGPU_BACKEND="${WGPU_BACKEND:-vulkan}"
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-/tmp}"
out="${CARGO_TARGET_DIR:-target}/cellmarch-bench"
rm -rf "$out"
cargo bench --bench paper
mkdir -p docs/paper-bench
rm -f docs/paper-bench/*
cp "$out"/report.md "$out"/runs.csv "$out"/settings.json "$out"/trade-*.svg docs/paper-bench/
echo "copied the report to docs/paper-bench/"

# docs/benchmarks.md's copy of the tables, between its paper-bench markers, one
# heading level below the report's (under its "## The paper's experiment").
python3 - <<'PY'
import re
report = open("docs/paper-bench/report.md").read()
start = report.index("## Table 1")
end = report.index("## Accuracy")
tables = re.sub(r"^(#+) ", lambda m: "#" * (len(m.group(1)) + 1) + " ", report[start:end], flags=re.M).strip()
header = report.splitlines()[2]
block = f"<!-- paper-bench:begin -->\n{header}\n\n{tables}\n<!-- paper-bench:end -->"
page = open("docs/benchmarks.md").read()
page, n = re.subn(r"<!-- paper-bench:begin -->.*?<!-- paper-bench:end -->", lambda _: block, page, flags=re.S)
if n != 1:
    raise SystemExit("docs/benchmarks.md has no paper-bench markers")
open("docs/benchmarks.md", "w").write(page)
print("docs/benchmarks.md: tables updated from docs/paper-bench/report.md")
PY
