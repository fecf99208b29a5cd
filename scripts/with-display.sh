#!/usr/bin/env bash
# Runs a command with an X display: the one in DISPLAY, else a private Xvfb
# (installed with apt-get where missing, as root, with the libraries winit
# opens), stopped afterwards.
# Usage: scripts/with-display.sh COMMAND [ARGS...]
set -euo pipefail
if [ -n "${DISPLAY:-}" ]; then
  exec "$@"
fi
# A window needs, besides an X server, the libraries winit opens at run time
# (found missing on a bare Debian 12: libXcursor, libXi, libxkbcommon-x11).
if ! command -v Xvfb >/dev/null 2>&1 || ! ldconfig -p | grep -q "libxkbcommon-x11.so.0" ||
  ! ldconfig -p | grep -q "libXcursor.so.1" || ! ldconfig -p | grep -q "libXi.so.6"; then
  bash "$(dirname "$0")/need-packages.sh" "a window without a display" \
    xvfb libxcursor1 libxi6 libxkbcommon-x11-0
fi
# A display number no other X server holds.
display=97
while [ -e "/tmp/.X11-unix/X$display" ] || [ -e "/tmp/.X$display-lock" ]; do
  display=$((display + 1))
done
Xvfb ":$display" -screen 0 1600x1000x24 >/dev/null 2>&1 &
xvfb=$!
trap 'kill $xvfb 2>/dev/null || true' EXIT
for _ in $(seq 50); do
  [ -e "/tmp/.X11-unix/X$display" ] && break
  sleep 0.1
done
DISPLAY=":$display" "$@"
