# Runtime defaults: GPU when there is one, all cores, seed 0, run folders under runs/.
runtime:
  device: auto   # auto | cpu | cuda | cuda:N
  threads: auto  # auto (all cores) | N
  seed: 0        # root seed; every component derives its own from it
  numerics: native  # native (this CPU's fastest kernels) | portable (the same floats on any
                    # x86-64 CPU with AVX2 + FMA; docs/reproducibility.md)
  allow_nonfinite_obs: false  # true: NaN/Inf observations reach the networks (else refused)
  cuda_graph: false  # true: on CUDA, the sampler loop replays as one CUDA graph per batch size
run:
  root: runs     # run folders: runs/<YYYY-MM-DD>/<HH-MM-SS>_<name>/
