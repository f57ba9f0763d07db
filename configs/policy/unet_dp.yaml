# Diffusion Policy's low-dim UNet (Push-T low-dim: 65,783,298 parameters with 20-d observations).
policy:
  horizon: 16
  n_obs_steps: 2
  n_action_steps: 8
  unet:
    down_dims: [256, 512, 1024]
    kernel_size: 5
    n_groups: 8
    step_embed_dim: 256
    cond_predict_scale: true
