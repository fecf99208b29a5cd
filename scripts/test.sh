#!/usr/bin/env bash
# Runs every test of the workspace. Installs what the tests need where it is
# missing (as root, with apt-get), or says what to install.
set -euo pipefail
cd "$(dirname "$0")/.."

if ! command -v cargo >/dev/null 2>&1; then
  echo "cargo not found: install Rust first (https://rustup.rs), then run this again." >&2
  exit 1
fi

# The build compiles C and C++ (rustup installs no C toolchain).
if ! command -v cc >/dev/null 2>&1 || ! command -v c++ >/dev/null 2>&1; then
  bash scripts/need-packages.sh "a C toolchain for the build" build-essential
fi
# The GPU tests run on Mesa's lavapipe (a Vulkan driver on the CPU) where there is no GPU.
if ! ls /usr/share/vulkan/icd.d/lvp_icd*.json >/dev/null 2>&1; then
  bash scripts/need-packages.sh "Mesa's Vulkan driver, for the GPU tests" libvulkan1 mesa-vulkan-drivers
fi
# A test forces wgpu's GL backend, whose llvmpipe adapter comes from Mesa's EGL.
if ! ldconfig -p | grep -q "libEGL_mesa.so.0"; then
  bash scripts/need-packages.sh "Mesa's EGL, for the GL adapter's test" libegl1 libegl-mesa0
fi
export WGPU_BACKEND="${WGPU_BACKEND:-vulkan}"
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-/tmp}"
# With the driver in place, a GPU test that finds no adapter fails instead of skipping.
export CELLMARCH_REQUIRE_GPU="${CELLMARCH_REQUIRE_GPU:-1}"

cargo test --workspace --all-targets
cargo test --workspace --doc
