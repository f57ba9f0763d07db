# A small ConditionalUnet1D for CPU experiments (docs/benchmarks.md, "The UNet alone": ~1.8 ms
# per forward at batch 1 on a 2-core CPU).
policy:
  horizon: 16
  n_obs_steps: 2
  n_action_steps: 8
  unet:
    down_dims: [64, 128, 256]
    kernel_size: 5
    n_groups: 8
    step_embed_dim: 128
    cond_predict_scale: true
