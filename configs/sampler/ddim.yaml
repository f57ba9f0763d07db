# DDIM with 50 steps (the paper's DP-ddim baseline), deterministic.
sampler:
  type: ddim
  num_inference_steps: 50
  ddim:        # the keys of type ddim
    eta: 0.0
