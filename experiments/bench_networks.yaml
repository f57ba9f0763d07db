# `hcp bench experiments/bench_networks.yaml runtime.threads=1`: the UNets alone, side by side
# under every conv_impl (docs/benchmarks.md): one NFE at batch 1 and 8, and a teacher and a
# distillation training step at batch 64 and 256, each beside its floor measured on this machine.
# Untrained weights (timing does not depend on them); Avoiding's shapes (obs 4-d x 2 steps,
# action 2-d, horizon 16).
name: bench_networks
description: UNet forward and training-step cost per conv_impl (issue 18), docs/benchmarks.md.
defaults: [runtime/default, policy/unet_small, diffusion/paper_k80]
policy:
  shape_meta:
    action_dim: 2
    obs: {state: [4]}
sampler:
  type: ddpm
bench:
  samplers: []
  networks:
    - policy/unet_small
    - policy/unet_small down_dims=[32,64,128]
    - policy/unet_dp
  conv_impls: [aten, gemm, auto]
  network_batch_sizes: [1, 8]
  train_batch_sizes: [64, 256]
  calls: 30
  warmup: 3
  train_calls: 3
