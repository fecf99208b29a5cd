#!/usr/bin/env bash
# Runs every test of the workspace. Installs what the tests need where it is
# missing (as root, with apt-get), or says what to install.
set -euo pipefail
cd "$(dirname "$0")/.."

if ! command -v cargo >/dev/null 2>&1; then
  echo "cargo not found: install Rust first (https://rustup.rs), then run this again." >&2
  exit 1
fi

# Nothing beyond Rust is needed yet; the render issue adds Mesa's lavapipe here.
cargo test --workspace --all-targets
cargo test --workspace --doc
