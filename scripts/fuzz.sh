#!/usr/bin/env bash
# Builds the libFuzzer harnesses of test/fuzz/ with clang, ASan and UBSan into build-fuzz/ (a
# build of its own: the main build is untouched), then runs each for SECONDS (default 30) from
# its seed corpus. New inputs go to build-fuzz/corpus/<harness>/ (not the repository); a crash
# leaves build-fuzz/artifacts/<harness>/crash-* and makes this script exit 1. Reproduce one with
#   build-fuzz/fuzz_<harness> build-fuzz/artifacts/<harness>/crash-...
# and turn it into a regression test of the normal suite.
#   scripts/fuzz.sh            # 30 s per harness (what CI runs)
#   scripts/fuzz.sh 600 pickle # one harness, 10 minutes
#   scripts/fuzz.sh 60 dataset_bytes  # byte mutations of HDF5 files: finds libhdf5's own bugs
# HCP_FUZZ_SEED=N fixes libFuzzer's seed (CI uses 1, so that its runs differ only in how far the
# time budget gets); unset or 0, each run draws its own.
set -euo pipefail
cd "$(dirname "$0")/.."
seconds="${1:-30}"
shift || true
harnesses=("$@")
[ ${#harnesses[@]} -eq 0 ] && harnesses=(pickle d3il config zip zarr dataset)

# clang and its fuzzer runtime (Debian: clang, libclang-rt-14-dev), installed when missing.
if ! command -v clang++ >/dev/null 2>&1 ||
   ! ls /usr/lib/llvm-*/lib/clang/*/lib/linux/libclang_rt.fuzzer-x86_64.a >/dev/null 2>&1; then
  if [ "$(id -u)" -ne 0 ]; then
    echo "fuzz: clang++ or libFuzzer missing: sudo apt-get install clang libclang-rt-14-dev" >&2
    exit 1
  fi
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends clang libclang-rt-14-dev
fi

CC=clang CXX=clang++ cmake -S test/fuzz -B build-fuzz -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null
cmake --build build-fuzz --parallel "${HCP_BUILD_JOBS:-$(nproc)}" >/dev/null

# allocator_may_return_null: a size read from a corrupt HDF5 header makes libhdf5 ask malloc for
# 2^62 bytes; glibc returns null and HDF5 reports an error, which ASan would otherwise call a
# crash. lsan.supp: libhdf5's own leaks on corrupt files (ours are not suppressed).
export ASAN_OPTIONS="allocator_may_return_null=1${ASAN_OPTIONS:+:$ASAN_OPTIONS}"
export LSAN_OPTIONS="suppressions=$PWD/test/fuzz/lsan.supp${LSAN_OPTIONS:+:$LSAN_OPTIONS}"

status=0
for h in "${harnesses[@]}"; do
  seeds=(test/fuzz/corpus/"$h")
  [ "$h" = pickle ] && seeds+=(test/data/pickle)
  mkdir -p build-fuzz/corpus/"$h" build-fuzz/artifacts/"$h"
  echo "fuzz: $h for ${seconds} s"
  if ! build-fuzz/fuzz_"$h" -seed="${HCP_FUZZ_SEED:-0}" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 \
       -max_len=65536 -print_final_stats=1 -artifact_prefix=build-fuzz/artifacts/"$h"/ \
       build-fuzz/corpus/"$h" "${seeds[@]}" >build-fuzz/"$h".log 2>&1; then
    echo "fuzz: $h FOUND A FAILURE (build-fuzz/$h.log):" >&2
    grep -E "ERROR|SUMMARY|Test unit written|==[0-9]+==" build-fuzz/"$h".log | head -20 >&2
    status=1
  else
    grep -E "stat::number_of_executed_units|cov:" build-fuzz/"$h".log | tail -2 | tr '\n' ' '
    echo
  fi
done
exit $status
