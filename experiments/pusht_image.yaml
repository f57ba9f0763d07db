# Push-T-Sim from pixels with Diffusion Policy's image architecture: a ResNet18 with GroupNorm per
# camera (random 84 x 84 crops in training, the centre crop in evaluation, SpatialSoftmax with 32
# keypoints) and DP's image UNet [512, 1024, 2048] (251.5 M parameters + 11.2 M for the encoder),
# trained with the paper's teacher recipe, then distilled and sampled like table1_sim.
#
# Cost: this is a GPU experiment. On the 2-core CPU of docs/benchmarks.md one training step of
# batch 64 takes minutes (docs/envs_pusht.md, "Image policy", has the measured figure), so 20000
# steps are out of reach there; tests run the same path with a tiny UNet on 48 x 48 frames.
#   build/hcp run experiments/pusht_image.yaml
name: pusht_image
description: Push-T-Sim from 96 x 96 images (DP's ResNet18-GN encoder and image UNet)
defaults: [runtime/default, policy/unet_dp_image, diffusion/paper_k80, train/teacher,
           distill/ctm_dsm, env/pusht, dataset/pusht_image, sampler/hcp]
runtime:
  numerics: portable  # the same table on any x86-64 CPU with AVX2 + FMA (docs/reproducibility.md)
collect:
  episodes: 200
  seed: 0
train:
  batch_size: 64       # DP's image recipe (batch 64); the rest is the paper's teacher recipe
distill:
  batch_size: 64
eval:
  episodes: 100
  num_envs: 10
  seed: 0
  video_episodes: [0]
tasks:
  - {name: Push-T-Sim (image)}
methods:
  - {name: DP-ddpm, set: {sampler: {type: ddpm, num_inference_steps: 0}}}
  - {name: DP-ddim, set: {sampler: {type: ddim, num_inference_steps: 50, ddim: {eta: 0.0}}}}
  - {name: HCP w/o t_s*, set: {sampler: {type: hcp, num_inference_steps: 0, prefix_steps: 5}}}
  - {name: HCP, set: {sampler: {type: hcp, num_inference_steps: 0, prefix_steps: 25}}}
