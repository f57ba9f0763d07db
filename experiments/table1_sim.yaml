# The paper's Table I (simulated multi-modal tasks) with the paper's settings: the DDPM teacher
# with K = 80, Diffusion Policy's UNet ([256, 512, 1024]) and training recipe (20000 steps of
# batch 256), CTM + DSM distillation (5000 steps), 100 trials per task with fixed seeds.
# Two tasks (the table's columns): Avoiding-Sim (MuJoCo, 96 scripted demos, 4 per mode) and
# Push-T (Box2D) on Diffusion Policy's 206 human demos, as the paper trains it, with DP's keypoint
# observation; its rows report Acc. and DP's Score (docs/envs_pusht.md). Import them first:
#   build/hcp import zarr ../shared/data/dp_pusht/pusht_cchi_v7_replay.zarr --out data/pusht_dp.h5 --no-images
#
# Expected time: hours on a CPU (docs/experiments.md has the measured rates); a GPU is the
# intended device (`runtime.device: auto` picks it). The CPU-sized version is quickstart.yaml.
name: table1_sim
description: The paper's Table I on simulated tasks (paper settings)
defaults: [runtime/default, policy/unet_dp, diffusion/paper_k80, train/teacher, distill/ctm_dsm,
           env/avoiding, sampler/hcp]
runtime:
  numerics: portable  # the same table on any x86-64 CPU with AVX2 + FMA (docs/reproducibility.md)
collect:
  episodes: 96         # D3IL's Avoiding data set size (4 demos per mode)
  seed: 0
dataset:
  obs_keys: [state]
  val_ratio: 0.05
eval:
  episodes: 100
  num_envs: 10
  seed: 0
  video_episodes: [0]
tasks:
  - {name: Avoiding-Sim, set: {env.type: avoiding}}
  - name: Push-T
    set: {env.type: pusht, env.pusht.obs: keypoints, dataset.path: data/pusht_dp.h5,
          dataset.obs_keys: [keypoints], dataset.val_ratio: 0.02}
methods:
  - {name: DP-ddpm, set: {sampler: {type: ddpm, num_inference_steps: 0}}}
  - {name: DP-ddim, set: {sampler: {type: ddim, num_inference_steps: 50, ddim: {eta: 0.0}}}}
  - {name: HCP w/o t_s*, set: {sampler: {type: hcp, num_inference_steps: 0, prefix_steps: 5}}}
  - {name: HCP, set: {sampler: {type: hcp, num_inference_steps: 0, prefix_steps: 25}}}
  - {name: HCP t_s* auto, set: {sampler: {type: hcp, num_inference_steps: 0, prefix_steps: auto}}}
