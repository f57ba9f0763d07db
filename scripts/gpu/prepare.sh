#!/usr/bin/env bash
# Prepares .gpu/ (git-ignored), on a machine without a GPU, for a run of scripts/gpu/check.sh on
# a GPU machine (docs/benchmarks.md, "GPU"): the Debian packages of scripts/gpu/debs.txt
# (about 14 MB), and, with a built build/hcp, the quickstart's Avoiding dataset for the training
# timings (480 scripted demonstrations, 5 MB). Then copy the repository with .gpu/ to the GPU
# machine and run scripts/gpu/check.sh there.
set -euo pipefail
cd "$(dirname "$0")/../.."
mkdir -p .gpu/debs
packages=$(grep -v '^#' scripts/gpu/debs.txt | tr '\n' ' ')
# apt-get download writes into the current folder; as root it warns that _apt cannot read it.
(cd .gpu/debs && apt-get download $packages 2>&1 | grep -v "unsandboxed" || true)
count=$(ls .gpu/debs/*.deb 2>/dev/null | wc -l)
expected=$(echo $packages | wc -w)
if [ "$count" -lt "$expected" ]; then
  echo "prepare: $count of $expected packages in .gpu/debs (apt-get download failed for some)" >&2
  exit 1
fi
echo "prepare: $count packages in .gpu/debs ($(du -sh .gpu/debs | cut -f1))"
if [ -x build/hcp ]; then
  [ -f .gpu/avoiding_demos.h5 ] || build/hcp collect avoiding --episodes 480 --out .gpu/avoiding_demos.h5
  echo "prepare: .gpu/avoiding_demos.h5 ($(du -sh .gpu/avoiding_demos.h5 | cut -f1))"
else
  echo "prepare: no build/hcp, so no dataset: check.sh skips its training timings" >&2
fi
