#!/usr/bin/env bash
# The screenshot of the viewer in the README and docs/viewer.md: `cellmarch view --screenshot` saves the
# whole window once the first frame is on screen. Without a display it runs on
# Xvfb (scripts/with-display.sh).
set -euo pipefail
cd "$(dirname "$0")/.."
out="${1:-docs/viewer.png}"
export WGPU_BACKEND="${WGPU_BACKEND:-vulkan}"
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-/tmp}"
cargo build --release -q -p cellmarch-app
scripts/with-display.sh target/release/cellmarch view --scene holey-sphere --window 1280x860 --screenshot "$out"
echo "wrote $out"
