#!/usr/bin/env bash
# Installs the Debian packages HCP needs (only those missing), then configures and builds
# Release into build/. Idempotent: a second run installs nothing and rebuilds only what changed.
#
#   scripts/setup.sh                 # build/hcp (MuJoCo, Box2D, OpenCV), no tests
#   HCP_CMAKE_ARGS="-DHCP_BUILD_TESTS=ON" HCP_BUILD_TARGETS=all scripts/setup.sh  # scripts/test.sh
#   HCP_CMAKE_ARGS="-DHCP_WITH_MUJOCO=OFF" scripts/setup.sh
#   HCP_SKIP_INSTALL=1 scripts/setup.sh   # build only
# ccache, when installed (setup installs it), caches compiles across clean builds.
set -euo pipefail
cd "$(dirname "$0")/.."

# The dependencies of README.md's "Building by hand". libopenblas0-openmp switches the
# libblas.so.3 alternative that Debian's LibTorch links to OpenBLAS (measured 7.5x faster UNet
# forward than the reference BLAS).
packages=(
  build-essential cmake pkg-config
  libtorch-dev libopenblas0-openmp libgloo-dev
  libyaml-cpp-dev libspdlog-dev libfmt-dev libcli11-dev nlohmann-json3-dev
  libhdf5-dev libeigen3-dev libblosc-dev
  libmujoco-dev libqhull-dev libbox2d-dev libopencv-dev
  catch2 ccache clang-format
)
# HCP_EXTRA_PACKAGES: more Debian packages, e.g. scripts/test.sh's python3-torch (the Python
# torch.jit.load check of an exported archive).
# shellcheck disable=SC2206
packages+=(${HCP_EXTRA_PACKAGES:-})

if [ "${HCP_SKIP_INSTALL:-0}" != 1 ]; then
  missing=()
  for p in "${packages[@]}"; do
    if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
      missing+=("$p")
    fi
  done
  if [ ${#missing[@]} -gt 0 ]; then
    cmd="apt-get update && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends ${missing[*]}"
    if [ "$(id -u)" -ne 0 ]; then
      echo "setup: missing Debian packages: ${missing[*]}" >&2
      echo "setup: run as root:  sudo sh -c '$cmd'" >&2
      exit 1
    fi
    echo "setup: installing ${missing[*]}"
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${missing[@]}"
  fi
fi

jobs="${HCP_BUILD_JOBS:-$(nproc)}"
# shellcheck disable=SC2086
targets="${HCP_BUILD_TARGETS:-hcp}"
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release ${HCP_CMAKE_ARGS:-} >/dev/null
if [ "$targets" = all ]; then
  cmake --build build --parallel "$jobs"
  echo "setup: built everything in build/"
else
  cmake --build build --parallel "$jobs" --target $targets
  echo "setup: built $targets (build/hcp)"
fi
