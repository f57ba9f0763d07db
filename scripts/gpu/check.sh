#!/usr/bin/env bash
# The GPU checks of issues 18 and 21, on a machine with a CUDA GPU whose python3 has a CUDA torch
# (docs/benchmarks.md, "GPU"). Prepared where there is no GPU: run scripts/gpu/prepare.sh there,
# copy the repository with .gpu/ to the GPU machine, and run from its root, in two steps that
# share build-gpu/ (about 8 and 7 minutes):
#   HCP_GPU_PHASES="env deps configure build test" scripts/gpu/check.sh
#   HCP_GPU_PHASES="deps bench train" scripts/gpu/check.sh
# Phases: env (versions), deps (the carried Debian packages unpacked into /tmp/hcp-deps, never
# into /), configure and build (against that torch; MuJoCo, Box2D and OpenCV off), test (the
# CUDA cases: sampler graphs against the CPU to 1e-4), bench (the samplers eager / TorchScript /
# CUDA graph, the quickstart's and DP's UNets), train (steps/s on the GPU: 1 GPU, and 1 GPU in an
# NCCL group of one, then DP's UNet at batch 256). Default: all of them, in that order.
# Writes under $OUT (or the folder given): summary.txt (each step's exit and last lines),
# bench.json, env.txt and logs.tar.gz (every log in full): 8 files to copy back.
# HCP_TORCH_PREFIX replaces the Python torch's CMake prefix; HCP_GPU_CMAKE_ARGS adds CMake
# options (e.g. -DHCP_GLOO=OFF where the torch's Gloo headers do not build). For a dry run of
# the bench and training phases on a CPU: HCP_GPU_DEVICE=cpu HCP_GPU_DIST_BACKEND=gloo
# HCP_GPU_TRAIN_STEPS=40 "HCP_GPU_BENCH_ARGS=bench.calls=2 bench.warmup=1 bench.batch_sizes=[1]".
set -uo pipefail
cd "$(dirname "$0")/../.."
out=${1:-${OUT:-build-gpu/out}}
logs=build-gpu/logs
mkdir -p "$out" "$logs"
phases=${HCP_GPU_PHASES:-"env deps configure build test bench train"}
deps=/tmp/hcp-deps
status=0

note() { echo "[$(date +%T)] $*" | tee -a "$out/summary.txt"; }
has_phase() { [[ " $phases " == *" $1 "* ]]; }
# Runs a command with its whole output in $logs/NAME.log; its exit and last lines go to the
# console and to summary.txt.
logged() {
  local name=$1 lines=$2
  shift 2
  note "$name: $*"
  "$@" >"$logs/$name.log" 2>&1
  local rc=$?
  tail -n "$lines" "$logs/$name.log" | tee -a "$out/summary.txt"
  if [ $rc -eq 77 ]; then  # the test binary's "passed, but some cases were skipped"
    note "$name: exit 77 (passed; the SKIPPED lines above name the cases skipped)"
    return 0
  fi
  note "$name: exit $rc"
  [ $rc -eq 0 ] || status=1
  return $rc
}
finish() {
  tar -czf "$out/logs.tar.gz" -C "$logs" . 2>/dev/null
  note "done: status $status"
  exit $status
}

if has_phase env; then
  {
    nvidia-smi -L
    nvidia-smi --query-gpu=name,driver_version,memory.total,clocks.max.sm --format=csv
    python3 -c 'import torch; print("torch", torch.__version__, "cuda", torch.version.cuda,
"cxx11_abi", torch._C._GLIBCXX_USE_CXX11_ABI, "nccl", torch.cuda.nccl.version())'
    command -v nvcc && nvcc --version | tail -n 2
    cmake --version | head -n 1
    command -v ninja
    echo "cores $(nproc), kernel $(uname -r)"
  } >"$out/env.txt" 2>&1
  cat "$out/env.txt"
fi

if has_phase deps; then
  if ! ls .gpu/debs/*.deb >/dev/null 2>&1; then
    note "deps: no .gpu/debs/*.deb: run scripts/gpu/prepare.sh here first and carry .gpu"
    status=1
    finish
  fi
  mkdir -p "$deps/lib"
  for f in .gpu/debs/*.deb; do dpkg -x "$f" "$deps"; done
  # Only the sonames this machine's loader does not know go on the library path, so that its own
  # (newer) libraries stay in use for everything else.
  for so in "$deps"/usr/lib/x86_64-linux-gnu/*.so.* "$deps"/lib/x86_64-linux-gnu/*.so.*; do
    [ -e "$so" ] || continue
    name=$(basename "$so")
    ldconfig -p | grep -q "^[[:space:]]$name " || ln -sf "$so" "$deps/lib/$name"
  done
  note "deps: $(ls .gpu/debs/*.deb | wc -l) packages; private sonames: $(ls "$deps/lib" | tr '\n' ' ')"
fi
export LD_LIBRARY_PATH="$deps/lib${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"

if has_phase configure; then
  torch_prefix=${HCP_TORCH_PREFIX:-$(python3 -c "import torch; print(torch.utils.cmake_prefix_path)")}
  extra=()
  command -v ninja >/dev/null && extra+=(-G Ninja)
  command -v nvcc >/dev/null && extra+=(-DCMAKE_CUDA_COMPILER="$(command -v nvcc)")
  # NCCL's header: Python's nvidia-nccl package, when the CUDA toolkit has none.
  nccl_include=$(python3 -c "import nvidia.nccl, os; print(os.path.join(list(nvidia.nccl.__path__)[0], 'include'))" 2>/dev/null)
  [ -n "$nccl_include" ] && [ -f "$nccl_include/nccl.h" ] && extra+=(-DHCP_NCCL_INCLUDE_DIR="$nccl_include")
  # shellcheck disable=SC2206
  extra+=(${HCP_GPU_CMAKE_ARGS:-})
  logged configure 6 cmake -S . -B build-gpu "${extra[@]}" -DCMAKE_BUILD_TYPE=Release \
    -DCMAKE_PREFIX_PATH="$deps/usr;$torch_prefix" \
    -DHDF5_ROOT="$deps/usr/lib/x86_64-linux-gnu/hdf5/serial" -DHDF5_NO_FIND_PACKAGE_CONFIG_FILE=ON \
    -DHCP_WITH_MUJOCO=OFF -DHCP_WITH_BOX2D=OFF -DHCP_WITH_OPENCV=OFF || finish
  grep -E "hcp 0\.|no c10d" "$logs/configure.log" | tee -a "$out/summary.txt"
fi

if has_phase build; then
  logged build 15 cmake --build build-gpu -j "$(nproc)" --target hcp hcp_tests || finish
fi

if has_phase test; then
  # The CUDA cases, and the CPU cases of the samplers, the student and the process group.
  logged tests 40 build-gpu/test/hcp_tests "[cuda],[cuda_graph],[sampler],[consistency],[distributed]~[train]~[distill]"
fi

if has_phase bench; then
  # shellcheck disable=SC2206
  bench=(build-gpu/hcp bench experiments/bench_gpu.yaml run.root=build-gpu/runs
         "runtime.device=${HCP_GPU_DEVICE:-cuda}" ${HCP_GPU_BENCH_ARGS:-})
  logged bench_quickstart 30 "${bench[@]}"
  logged bench_dp 30 "${bench[@]}" "policy.unet.down_dims=[256,512,1024]" policy.unet.step_embed_dim=256
  # The runs' bench.json in one file.
  if ls build-gpu/runs/*/*_bench_gpu/bench.json >/dev/null 2>&1; then
    python3 - "$out/bench.json" build-gpu/runs/*/*_bench_gpu/bench.json <<'PY'
import json, sys
with open(sys.argv[1], "w") as f:
    json.dump({path: json.load(open(path)) for path in sys.argv[2:]}, f, indent=1)
PY
  fi
fi

if has_phase train; then
  if [ -f .gpu/avoiding_demos.h5 ]; then
    # The quickstart's teacher on the GPU: 1 GPU, then the same in an NCCL group of one (the
    # bucketed all-reduce of every step, over one rank); then DP's UNet at batch 256. Each
    # run's steps/s is the mean of its metrics.csv column after the first logged row.
    train=(build-gpu/hcp train experiments/quickstart.yaml dataset.path=.gpu/avoiding_demos.h5
           run.root=build-gpu/runs "runtime.device=${HCP_GPU_DEVICE:-cuda}" train.val_every=100000
           train.checkpoint_every=100000 train.log_every=50)
    rate() {
      local folder
      folder=$(grep -v '^\[' "$logs/$1.log" | tail -n 1)
      python3 - "$folder/metrics.csv" "$1" <<'PY' | tee -a "$out/summary.txt"
import csv, sys
rows = [r for r in csv.DictReader(open(sys.argv[1])) if r.get("steps_per_s")]
rates = [float(r["steps_per_s"]) for r in rows[1:]] or [float(r["steps_per_s"]) for r in rows]
print(f"{sys.argv[2]}: {sum(rates) / len(rates):.2f} steps/s over {len(rates)} logged rows")
PY
    }
    steps=${HCP_GPU_TRAIN_STEPS:-400}
    logged train_1gpu 3 "${train[@]}" train.steps="$steps" && rate train_1gpu
    logged train_1gpu_nccl 3 "${train[@]}" train.steps="$steps" runtime.dist_group_of_one=true \
      "runtime.dist_backend=${HCP_GPU_DIST_BACKEND:-nccl}" && rate train_1gpu_nccl
    logged train_dp_b256 3 "${train[@]}" train.steps=$((steps / 4)) train.batch_size=256 \
      "policy.unet.down_dims=[256,512,1024]" policy.unet.step_embed_dim=256 && rate train_dp_b256
  else
    note "train: no .gpu/avoiding_demos.h5 (scripts/gpu/prepare.sh with a built build/hcp makes it)"
  fi
fi

finish
