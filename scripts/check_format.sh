#!/usr/bin/env bash
# Checks that the C++ lines changed since BASE follow .clang-format (Google style, 100 columns).
# Only changed lines are checked, so older code is reformatted as it is touched, never in bulk.
#   scripts/check_format.sh            # the last commit (BASE = HEAD~1): what CI checks
#   scripts/check_format.sh origin/main  # everything on this branch, before pushing
#   scripts/check_format.sh --fix origin/main  # reformat those lines in the work tree
set -euo pipefail
cd "$(dirname "$0")/.."
fix=0
if [ "${1:-}" = --fix ]; then fix=1; shift; fi
base="${1:-HEAD~1}"
if ! git rev-parse --verify -q "$base^{commit}" >/dev/null; then
  echo "check_format: no commit '$base' to compare with (a shallow clone?): nothing checked" >&2
  exit 0
fi
if ! command -v git-clang-format >/dev/null 2>&1; then
  echo "check_format: git-clang-format not found: install the Debian package clang-format" >&2
  exit 1
fi
paths=(hcp apps envs test examples)
if [ "$fix" = 1 ]; then
  git clang-format --extensions cpp,h "$base" -- "${paths[@]}" || true
  exit 0
fi
out="$(git clang-format --diff --extensions cpp,h "$base" -- "${paths[@]}" 2>&1 || true)"
case "$out" in
  *"no modified files to format"* | *"did not modify any files"* | "")
    echo "check_format: the C++ lines changed since $base follow .clang-format"
    ;;
  *)
    printf '%s\n' "$out"
    echo "check_format: the lines above changed since $base do not follow .clang-format;" \
         "run scripts/check_format.sh --fix $base" >&2
    exit 1
    ;;
esac
