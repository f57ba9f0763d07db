# `hcp bench experiments/bench_gpu.yaml` on a machine with a CUDA GPU and an hcp built against a
# CUDA LibTorch (docs/benchmarks.md, "GPU"; scripts/gpu/check.sh runs it): the samplers of the
# paper's Table I with the quickstart's UNet, each eager, as its TorchScript export and replayed
# as one CUDA graph, at batch 1 and 8. For Diffusion Policy's low-dim UNet:
#   hcp bench experiments/bench_gpu.yaml "policy.unet.down_dims=[256,512,1024]" policy.unet.step_embed_dim=256
# Untrained weights (timing does not depend on them); Avoiding's shapes (obs 4-d, action 2-d).
name: bench_gpu
description: Sampler latency on a GPU, eager vs TorchScript vs CUDA graph (issue 18), docs/benchmarks.md.
defaults: [runtime/default, policy/unet_small, diffusion/paper_k80]
runtime:
  device: cuda
policy:
  shape_meta:
    action_dim: 2
    obs: {state: [4]}
  unet:
    down_dims: [32, 64, 128]   # the quickstart's
sampler:
  type: ddpm
bench:
  samplers:
    - sampler/ddpm
    - sampler/hcp
    - sampler/hcp_no_ts
    - sampler/consistency
  batch_sizes: [1, 8]
  calls: 50
  warmup: 5
  torchscript: true
  cuda_graph: true
