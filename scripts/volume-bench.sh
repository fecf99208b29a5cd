#!/usr/bin/env bash
# The volume path from file to PNG: makes the twelve-blob volumes of
# examples/blobs.rs (fixed seed) at the sizes given (default: 256 512), renders
# each with `cellmarch render VOLUME --method exact --cpu --size 512x512` under
# /usr/bin/time -v (best wall time of 3 runs, the file in the page cache), and
# prints a markdown table: wall time, peak memory against the samples' bytes,
# and the time of each phase from RUST_LOG=info; then the viewer on the same
# file, from its start to the screenshot of its first frame (`view --screenshot`,
# on Xvfb where there is no display). With --docs, the table also
# goes into docs/benchmarks.md between its volume-bench markers.
set -euo pipefail
cd "$(dirname "$0")/.."
docs=0
sizes=()
for a in "$@"; do
  case "$a" in
    --docs) docs=1 ;;
    *) sizes+=("$a") ;;
  esac
done
[ ${#sizes[@]} -gt 0 ] || sizes=(256 512)
target="${CARGO_TARGET_DIR:-target}"
cargo build --release --quiet -p cellmarch-app
cargo build --release --quiet --example blobs
work="${CELLMARCH_BENCH_DIR:-$target/volume-bench}"
mkdir -p "$work"
for n in "${sizes[@]}"; do
  volume="$work/blobs-$n.npy"
  [ -s "$volume" ] || "$target/release/examples/blobs" "$n" "$volume"
  for run in 1 2 3; do
    RUST_LOG=info /usr/bin/time -v "$target/release/cellmarch" render "$volume" --method exact --cpu \
      --size 512x512 -o "$work/blobs-$n.png" >"$work/blobs-$n.run$run.log" 2>&1
  done
  # The viewer: from its start to the screenshot of its first frame (then it quits).
  RUST_LOG=info scripts/with-display.sh /usr/bin/time -v "$target/release/cellmarch" view "$volume" \
    --method exact --screenshot "$work/view-$n.png" 2>"$work/view-$n.log" >/dev/null
done
python3 - "$work" "$docs" "${sizes[@]}" <<'PY'
import re, subprocess, sys
work, docs, sizes = sys.argv[1], sys.argv[2] == "1", sys.argv[3:]
cpu = subprocess.run(["sh", "-c", "grep -m1 'model name' /proc/cpuinfo | cut -d: -f2"], capture_output=True, text=True).stdout.strip()
cores = subprocess.run(["nproc"], capture_output=True, text=True).stdout.strip()
date = subprocess.run(["date", "-u", "+%Y-%m-%d"], capture_output=True, text=True).stdout.strip()
phase_names = ["read volume", "fit volume", "exact active-cell search", "sparse cells", "write outputs"]
def seconds(text):
    parts = [float(p) for p in text.split(":")]
    return sum(p * 60 ** i for i, p in enumerate(reversed(parts)))
rows = []
for n in sizes:
    best = None
    for run in (1, 2, 3):
        log = open(f"{work}/blobs-{n}.run{run}.log").read()
        wall = seconds(re.search(r"Elapsed \(wall clock\) time.*?: (\S+)", log).group(1))
        peak = int(re.search(r"Maximum resident set size \(kbytes\): (\d+)", log).group(1)) * 1024
        phases = {}
        for name in phase_names:
            m = re.search(re.escape(name) + r"(?: done in ([\d.]+) s|: ([\d.]+) ms)", log)
            if m:
                phases[name] = float(m.group(1)) * 1e3 if m.group(1) else float(m.group(2))
        frame = re.search(r"([\d.]+) ms per frame", log)
        if best is None or wall < best[0]:
            best = (wall, peak, phases, float(frame.group(1)) if frame else None)
    wall, peak, phases, frame = best
    samples = int(n) ** 3 * 4
    cells = " | ".join(f"{phases[p]:.0f}" if p in phases else "-" for p in phase_names)
    view = open(f"{work}/view-{n}.log").read()
    view_wall = seconds(re.search(r"Elapsed \(wall clock\) time.*?: (\S+)", view).group(1))
    view_frames = re.findall(r"cpu frame (\d+x\d+): ([\d.]+) ms", view)
    view_frame = f"{view_frames[-1][1]} ms at {view_frames[-1][0]}" if view_frames else "-"
    rows.append(f"| {n}^3 | {samples / 1e6:.0f} MB | {wall:.2f} s | {peak / 1e6:.0f} MB ({peak / samples:.2f}x) | {cells} | {frame:.1f} | {view_wall:.2f} s ({view_frame}) |")
header = (f"`scripts/volume-bench.sh {' '.join(sizes)}`, {date}, {cores} cores ({cpu}): the twelve-blob volume "
          "(`examples/blobs.rs`), `render VOLUME --method exact --cpu --size 512x512` from file to PNG, "
          "best wall time of 3 runs (`/usr/bin/time -v`), phases in ms from `RUST_LOG=info`.")
table = "\n".join([
    header, "",
    "| volume | samples | file to PNG | peak memory (x samples) | read | fit | active cells | sparse cells | write | frame (ms) | viewer: start to first frame's screenshot (its frame) |",
    "|---|---|---|---|---|---|---|---|---|---|---|",
] + rows)
print(table)
if docs:
    page = open("docs/benchmarks.md").read()
    block = f"<!-- volume-bench:begin -->\n{table}\n<!-- volume-bench:end -->"
    page, count = re.subn(r"<!-- volume-bench:begin -->.*?<!-- volume-bench:end -->", lambda _: block, page, flags=re.S)
    if count != 1:
        raise SystemExit("docs/benchmarks.md has no volume-bench markers")
    open("docs/benchmarks.md", "w").write(page)
PY
