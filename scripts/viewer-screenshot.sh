#!/usr/bin/env bash
# The README's screenshot of the viewer: `cellmarch view --screenshot` saves the
# whole window once the first frame is on screen. Without a display it runs on
# Xvfb (installed with apt-get where missing, as root).
set -euo pipefail
cd "$(dirname "$0")/.."
out="${1:-docs/viewer.png}"
export WGPU_BACKEND="${WGPU_BACKEND:-vulkan}"
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-/tmp}"
cargo build --release -q -p cellmarch-app
view=(target/release/cellmarch view --scene holey-sphere --window 1280x860 --screenshot "$out")
if [ -n "${DISPLAY:-}" ]; then
  "${view[@]}"
  exit
fi
if ! command -v Xvfb >/dev/null 2>&1; then
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq xvfb >/dev/null
  else
    echo "no DISPLAY and no Xvfb: run 'sudo apt-get install -y xvfb', then this again." >&2
    exit 1
  fi
fi
Xvfb :97 -screen 0 1600x1000x24 >/dev/null 2>&1 &
xvfb=$!
trap 'kill $xvfb' EXIT
sleep 1
DISPLAY=:97 "${view[@]}"
echo "wrote $out"
