# `hcp bench experiments/bench.yaml`: NFE and latency of the samplers of the paper's Table I
# (docs/benchmarks.md): DDPM 80 steps, DDIM 50, HCP 25-step prefix + jump, HCP w/o t_s* (5 + 1),
# and the one-step consistency baseline (1).
# Untrained weights unless --teacher / --student are given (timing does not depend on them);
# the shapes are Avoiding's (obs 4-d, action 2-d) with the small CPU UNet.
name: bench
description: Sampler latency (NFE, median / p90 per action sequence), docs/benchmarks.md.
defaults: [runtime/default, policy/unet_small, diffusion/paper_k80]
policy:
  shape_meta:
    action_dim: 2
    obs: {state: [4]}
sampler:
  type: ddpm
bench:
  samplers:
    - sampler/ddpm
    - sampler/ddim
    - sampler/hcp
    - sampler/hcp_no_ts
    - sampler/consistency
  batch_sizes: [1, 8]
  calls: 50
  warmup: 5
