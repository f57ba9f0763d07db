#!/bin/sh
# ctest python_torch_jit_load: HCP_TESTS (the Catch binary) writes both archive kinds and the C++
# eager policy's actions, then check_export.py loads them with Python's torch.jit.load (the
# hcp_ops one after torch.ops.load_library of LIBHCP_OPS) and compares.
# Usage: run_check_export.sh HCP_TESTS CHECK_EXPORT.py LIBHCP_OPS.so The interpreter is $HCP_PYTHON, else the first of python3 and /usr/bin/python3 that
# imports torch (Debian's python3-torch is under /usr/bin, which a pyenv python3 on PATH hides).
# Without one it exits 77 (ctest: skipped); under CI=true, where scripts/test.sh has installed
# python3-torch, a missing torch is a failure.
set -e
tests="$1"
script="$2"
library="$3"
python=""
for candidate in ${HCP_PYTHON:-} python3 /usr/bin/python3; do
  if "$candidate" -c "import torch" >/dev/null 2>&1; then
    python="$candidate"
    break
  fi
done
if [ -z "$python" ]; then
  echo "SKIPPED: no python3 here imports torch (Debian: apt-get install python3-torch), so the"
  echo "Python torch.jit.load check of an exported archive did not run."
  if [ "${CI:-}" = true ]; then
    echo "CI=true: a tool that CI provides is missing, so this is a failure."
    exit 1
  fi
  exit 77
fi
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
HCP_PYTHON_FIXTURE_DIR="$dir" "$tests" "[.python_fixture]" >/dev/null
"$python" "$script" "$dir" "$library"
