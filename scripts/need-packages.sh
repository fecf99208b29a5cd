#!/usr/bin/env bash
# Installs the Debian packages named (apt-get, as root) that are not installed
# yet, saying why; where it cannot install, names them and fails.
# Usage: scripts/need-packages.sh "WHY" PACKAGE...
set -euo pipefail
why="$1"
shift
if ! command -v dpkg-query >/dev/null 2>&1; then
  echo "needed: the Debian packages $* ($why), or your system's equivalents; install them, then this again." >&2
  exit 1
fi
missing=()
for package in "$@"; do
  if ! dpkg-query -W -f='${Status}' "$package" 2>/dev/null | grep -q "ok installed"; then
    missing+=("$package")
  fi
done
[ ${#missing[@]} -eq 0 ] && exit 0
if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
  echo "installing ${missing[*]} ($why)" >&2
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
else
  echo "missing ${missing[*]} ($why): run 'sudo apt-get install -y ${missing[*]}', then this again." >&2
  exit 1
fi
