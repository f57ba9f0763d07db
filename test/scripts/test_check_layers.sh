#!/usr/bin/env bash
# Checks scripts/check_layers.sh on small trees of the repository's shape: an upward include fails
# with its path:line, the same tree with that include fixed passes, and a cycle of DEPS fails.
#   bash test/scripts/test_check_layers.sh   # ctest's `layering_self_test`
set -euo pipefail
check="$(cd "$(dirname "$0")/../.." && pwd)/scripts/check_layers.sh"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
failed=0

# expect NAME RC PATTERN: the last run exited RC and its output holds PATTERN (a fixed string).
expect() {
  if [ "$rc" -ne "$2" ]; then
    echo "FAIL $1: check_layers.sh exited $rc, expected $2; its output:"; sed 's/^/  /' "$tmp/out"
    failed=1
  elif ! grep -qF -- "$3" "$tmp/out"; then
    echo "FAIL $1: its output lacks '$3'; it was:"; sed 's/^/  /' "$tmp/out"
    failed=1
  else
    echo "ok   $1: exit $rc, '$3'"
  fi
}
run_check() {
  rc=0
  bash "$check" --root "$1" >"$tmp/out" 2>&1 || rc=$?
}

# a is the ground floor, b depends on a; a file of a includes a header of b.
tree="$tmp/upward"
mkdir -p "$tree/hcp/a" "$tree/hcp/b"
cat >"$tree/hcp/CMakeLists.txt" <<'EOF'
hcp_add_module(a
  SOURCES a/a.cpp)
# b lists its DEPS in a variable, as hcp/CMakeLists.txt does.
set(B_DEPS hcp::a)
hcp_add_module(b
  SOURCES b/x.cpp
  DEPS ${B_DEPS})
EOF
printf '#pragma once\n' >"$tree/hcp/a/a.h"
printf '#pragma once\n#include "hcp/a/a.h"\n' >"$tree/hcp/b/x.h"
printf '#include "hcp/b/x.h"\n' >"$tree/hcp/b/x.cpp"
printf '#include "hcp/a/a.h"\n\n#include "hcp/b/x.h"\n' >"$tree/hcp/a/a.cpp"
run_check "$tree"
expect "upward include" 1 \
  "hcp/a/a.cpp:3: hcp/a includes hcp/b/x.h, but hcp::a does not depend on hcp::b (hcp/CMakeLists.txt)"

printf '#include "hcp/a/a.h"\n' >"$tree/hcp/a/a.cpp"
run_check "$tree"
expect "include fixed" 0 "check_layers: 2 libraries, 3 includes, no upward or cyclic include"

# a and b depend on each other.
tree="$tmp/cycle"
mkdir -p "$tree/hcp/a" "$tree/hcp/b"
cat >"$tree/hcp/CMakeLists.txt" <<'EOF'
hcp_add_module(a SOURCES a/a.cpp DEPS hcp::b)
hcp_add_module(b SOURCES b/x.cpp DEPS hcp::a)
EOF
printf '#include "hcp/b/x.h"\n' >"$tree/hcp/a/a.cpp"
printf '#include "hcp/a/a.h"\n' >"$tree/hcp/b/x.cpp"
run_check "$tree"
expect "cycle of DEPS" 1 \
  "check_layers: a cycle in the declared DEPS: hcp::a -> hcp::b -> hcp::a (hcp/CMakeLists.txt)"

if [ "$failed" -ne 0 ]; then
  echo "test_check_layers: FAILED" >&2
  exit 1
fi
echo "test_check_layers: the upward include, its fix and the cycle are each reported as expected"
