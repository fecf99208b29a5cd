#!/usr/bin/env bash
# The volume path from file to PNG: makes the twelve-blob volumes of
# examples/blobs.rs (fixed seed) at the sizes given (default: 256 512), writes
# each also as NIfTI-1 (.nii) and NRRD (.nrrd, raw) with the same f32 samples,
# renders each file with `cellmarch render VOLUME --iso 0 --method exact --cpu
# --size 512x512` under /usr/bin/time -v (best wall time of 3 runs, the file in
# the page cache), and prints a markdown table: wall time, peak memory against
# the samples' bytes, and the time of each phase from RUST_LOG=info; then the
# viewer on the .npy file, from its start to its first frame on screen (`view
# --screenshot`, on Xvfb where there is no display: the log's "first frame on
# screen", and the whole run until the screenshot is saved and the window
# closed). Where scikit-image is importable (by the Python in CELLMARCH_PYTHON,
# default python3), scikit-image's marching_cubes on the same .npy arrays (up
# to 512^3) goes in the same run, as the issue that asked for this path
# compared it: the mesh only, best of 3, and np.load apart. With --docs, the
# table also goes into docs/benchmarks.md between its volume-bench markers.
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
  # The same samples as NIfTI and NRRD: axis 0 of those files is the .npy's
  # last (fastest) axis, so the bytes after the header are the .npy's.
  for format in nii nrrd; do
    [ -s "$work/blobs-$n.$format" ] || python3 - "$volume" "$format" "$work/blobs-$n.$format" <<'PY'
import ast, struct, sys
source, format, out = sys.argv[1:]
with open(source, "rb") as f:
    magic, version = f.read(6), f.read(2)
    length = struct.unpack("<H" if version[0] == 1 else "<I", f.read(2 if version[0] == 1 else 4))[0]
    header = ast.literal_eval(f.read(length).decode("latin1"))
    assert header["descr"] == "<f4" and not header["fortran_order"], header
    nx, ny, nz = header["shape"]
    with open(out, "wb") as o:
        if format == "nrrd":
            o.write(f"NRRD0004\ntype: float\ndimension: 3\nsizes: {nz} {ny} {nx}\nencoding: raw\nendian: little\n"
                    "spacings: 1 1 1\n\n".encode())
        else:
            h = bytearray(352)
            struct.pack_into("<i", h, 0, 348)
            struct.pack_into("<8h", h, 40, 3, nz, ny, nx, 1, 1, 1, 1)
            struct.pack_into("<hh", h, 70, 16, 32)  # float32, 32 bits
            struct.pack_into("<8f", h, 76, 1, 1, 1, 1, 1, 1, 1, 1)
            struct.pack_into("<ff", h, 108, 352.0, 1.0)  # vox_offset, scl_slope
            h[344:348] = b"n+1\0"
            o.write(h)
        while chunk := f.read(1 << 24):
            o.write(chunk)
PY
  done
  for format in npy nii nrrd; do
    for run in 1 2 3; do
      RUST_LOG=info /usr/bin/time -v "$target/release/cellmarch" render "$work/blobs-$n.$format" --iso 0 --method exact \
        --cpu --size 512x512 -o "$work/blobs-$n-$format.png" >"$work/blobs-$n-$format.run$run.log" 2>&1
    done
  done
  # What a user would otherwise run: marching cubes on the same array.
  python="${CELLMARCH_PYTHON:-python3}"
  if [ "$n" -le 512 ] && "$python" -c "import skimage" 2>/dev/null; then
    "$python" - "$volume" >"$work/mc-$n.log" <<'PY'
import sys, time
import numpy as np
from skimage.measure import marching_cubes
best = None
for run in range(3):
    t0 = time.perf_counter()
    volume = np.load(sys.argv[1])
    t1 = time.perf_counter()
    _, faces, _, _ = marching_cubes(volume, level=0.0)
    t2 = time.perf_counter()
    if best is None or t2 - t1 < best[1]:
        best = (t1 - t0, t2 - t1, len(faces))
print(f"load {best[0]:.3f} s, marching_cubes {best[1]:.3f} s, {best[2]} triangles")
PY
  else
    rm -f "$work/mc-$n.log"
  fi
  # The viewer: from its start to its first frame on screen (then it quits).
  RUST_LOG=info scripts/with-display.sh /usr/bin/time -v "$target/release/cellmarch" view "$volume" \
    --method exact --screenshot "$work/view-$n.png" 2>"$work/view-$n.log" >/dev/null
done
python3 - "$work" "$docs" "${sizes[@]}" <<'PY'
import re, subprocess, sys
work, docs, sizes = sys.argv[1], sys.argv[2] == "1", sys.argv[3:]
cpu = subprocess.run(["sh", "-c", "grep -m1 'model name' /proc/cpuinfo | cut -d: -f2"], capture_output=True, text=True).stdout.strip()
cores = subprocess.run(["nproc"], capture_output=True, text=True).stdout.strip()
date = subprocess.run(["date", "-u", "+%Y-%m-%d"], capture_output=True, text=True).stdout.strip()
phase_names = ["read volume", "place samples", "fit volume", "exact active-cell search", "sparse cells", "write outputs"]
def seconds(text):
    parts = [float(p) for p in text.split(":")]
    return sum(p * 60 ** i for i, p in enumerate(reversed(parts)))
rows = []
for n in sizes:
    samples = int(n) ** 3 * 4
    for format in ("npy", "nii", "nrrd"):
        best = None
        for run in (1, 2, 3):
            log = open(f"{work}/blobs-{n}-{format}.run{run}.log").read()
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
        cells = " | ".join(f"{phases[p]:.0f}" if p in phases else "-" for p in phase_names)
        view, mc = "-", "-"
        if format == "npy":
            try:
                m = re.search(r"load ([\d.]+) s, marching_cubes ([\d.]+) s, (\d+) triangles", open(f"{work}/mc-{n}.log").read())
                mc = f"{float(m.group(2)):.2f} s, {int(m.group(3)):,} triangles (np.load {float(m.group(1)):.2f} s)"
            except (OSError, AttributeError):
                pass
            log = open(f"{work}/view-{n}.log").read()
            shown = re.search(r"first frame on screen: ([\d.]+) s", log)
            whole = seconds(re.search(r"Elapsed \(wall clock\) time.*?: (\S+)", log).group(1))
            frames = re.findall(r"cpu frame (\d+x\d+): ([\d.]+) ms", log)
            frame_text = f", its frame {frames[-1][1]} ms at {frames[-1][0]}" if frames else ""
            view = f"{float(shown.group(1)):.2f} s ({whole:.2f} s to the saved screenshot{frame_text})" if shown else "-"
        rows.append(f"| {n}^3 | .{format} | {samples / 1e6:.0f} MB | {wall:.2f} s | {peak / 1e6:.0f} MB ({peak / samples:.2f}x) "
                    f"| {cells} | {frame:.1f} | {mc} | {view} |")
header = (f"`scripts/volume-bench.sh {' '.join(sizes)}`, {date}, {cores} cores ({cpu}): the twelve-blob volume "
          "(`examples/blobs.rs`) as .npy and the same f32 samples as .nii and .nrrd, "
          "`render VOLUME --iso 0 --method exact --cpu --size 512x512` from file to PNG, "
          "best wall time of 3 runs (`/usr/bin/time -v`), phases in ms from `RUST_LOG=info`; marching cubes: "
          "scikit-image's `marching_cubes(volume, level=0.0)` on the same array, best of 3, in the same run.")
table = "\n".join([
    header, "",
    "| volume | file | samples | file to PNG | peak memory (x samples) | read | place | fit | active cells | sparse cells | write | frame (ms) | marching cubes, same run (mesh only) | viewer (.npy): start to first frame on screen |",
    "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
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
