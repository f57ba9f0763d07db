# DDIM with 50 steps (the paper's DP-ddim baseline), deterministic.
sampler:
  type: ddim
  num_inference_steps: 50
  eta: 0.0
