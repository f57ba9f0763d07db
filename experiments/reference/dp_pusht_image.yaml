# Diffusion Policy's image Push-T policy shape (one 96x96 camera + 2-d agent position, 2-d action):
# `hcp info model` must report 251,511,938 UNet and 11,197,088 encoder parameters.
name: dp_pusht_image
defaults: [policy/unet_dp_image, diffusion/dp_k100]
policy:
  shape_meta:
    action_dim: 2
    obs: {image: [3, 96, 96], agent_pos: [2]}
