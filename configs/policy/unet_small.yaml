# A small ConditionalUnet1D for CPU experiments (DESIGN §11: ~2.25 ms forward at batch 1 here).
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
