# Force the CPU even where CUDA is present (e.g. for CPU timings next to GPU ones).
defaults: [runtime/default]
runtime:
  device: cpu
