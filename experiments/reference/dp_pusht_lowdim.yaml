# Diffusion Policy's low-dim Push-T policy shape (9 keypoints x 2 + agent x, y = 20-d obs,
# 2-d action): `hcp info model` must report 65,783,298 UNet parameters.
name: dp_pusht_lowdim
defaults: [policy/unet_dp, diffusion/dp_k100]
policy:
  shape_meta:
    action_dim: 2
    obs: {keypoints: [20]}
