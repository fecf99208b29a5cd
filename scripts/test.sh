#!/usr/bin/env bash
# Runs every test of the workspace. Installs what the tests need where it is
# missing (as root, with apt-get), or says what to install.
set -euo pipefail
cd "$(dirname "$0")/.."

if ! command -v cargo >/dev/null 2>&1; then
  echo "cargo not found: install Rust first (https://rustup.rs), then run this again." >&2
  exit 1
fi

# The GPU tests run on Mesa's lavapipe (a Vulkan driver on the CPU) where there is no GPU.
if ! ls /usr/share/vulkan/icd.d/lvp_icd*.json >/dev/null 2>&1; then
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
    echo "installing Mesa's Vulkan drivers (mesa-vulkan-drivers) for the GPU tests"
    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq mesa-vulkan-drivers >/dev/null
  else
    echo "Mesa's Vulkan driver is missing: run 'sudo apt-get install -y mesa-vulkan-drivers', then this again." >&2
    exit 1
  fi
fi
export WGPU_BACKEND="${WGPU_BACKEND:-vulkan}"
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-/tmp}"
# With the driver in place, a GPU test that finds no adapter fails instead of skipping.
export CELLMARCH_REQUIRE_GPU="${CELLMARCH_REQUIRE_GPU:-1}"

cargo test --workspace --all-targets
cargo test --workspace --doc
