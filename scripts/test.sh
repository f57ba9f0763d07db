#!/usr/bin/env bash
# Installs what is missing, builds (tests included), and runs the whole test suite with ctest.
set -euo pipefail
cd "$(dirname "$0")/.."
# python3-torch: test/python's check loads an exported archive with Python's torch.jit.load.
HCP_EXTRA_PACKAGES="${HCP_EXTRA_PACKAGES:-} python3-torch" \
  HCP_CMAKE_ARGS="${HCP_CMAKE_ARGS:-} -DHCP_BUILD_TESTS=ON" HCP_BUILD_TARGETS=all scripts/setup.sh
cd build
ctest --output-on-failure --parallel "${HCP_TEST_JOBS:-$(nproc)}"
