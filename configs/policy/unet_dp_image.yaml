# Diffusion Policy's image UNet and ResNet18-GN encoder (Push-T image: 251,511,938 UNet parameters;
# 11,197,088 per camera encoder).
policy:
  horizon: 16
  n_obs_steps: 2
  n_action_steps: 8
  unet:
    down_dims: [512, 1024, 2048]
    kernel_size: 5
    n_groups: 8
    step_embed_dim: 128
    cond_predict_scale: true
  encoder:
    crop_height: 84
    crop_width: 84
    crop: true
    num_keypoints: 32
