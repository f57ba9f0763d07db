#!/bin/sh
# ctest python_torch_jit_load: HCP_TESTS (the Catch binary) writes an archive and the C++ eager
# policy's actions, then check_export.py loads the archive with Python's torch.jit.load and
# compares. Exits 77 (ctest: skipped) when python3 cannot import torch.
set -e
tests="$1"
script="$2"
if ! python3 -c "import torch" >/dev/null 2>&1; then
  echo "SKIPPED: python3 cannot import torch on this machine (no PyTorch installed), so the"
  echo "Python torch.jit.load check of an exported archive did not run."
  exit 77
fi
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
HCP_PYTHON_FIXTURE_DIR="$dir" "$tests" "[.python_fixture]" >/dev/null
python3 "$script" "$dir/policy.pt" "$dir/fixture.json"
