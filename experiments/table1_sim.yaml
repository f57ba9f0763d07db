# The paper's Table I (simulated multi-modal tasks) with the paper's settings: the DDPM teacher
# with K = 80, Diffusion Policy's UNet ([256, 512, 1024]) and training recipe (20000 steps of
# batch 256), CTM + DSM distillation (5000 steps), 100 trials per task with fixed seeds.
# Two tasks (the table's columns): Avoiding-Sim (MuJoCo, 96 scripted demos, 4 per mode) and
# Push-T-Sim (Box2D, 200 scripted demos of both modes, state observations as in the paper's table).
#
# Expected time: hours on a CPU (docs/experiments.md has the measured rates); a GPU is the
# intended device (`runtime.device: auto` picks it). The CPU-sized version is quickstart.yaml.
name: table1_sim
description: The paper's Table I on simulated tasks (paper settings)
defaults: [runtime/default, policy/unet_dp, diffusion/paper_k80, train/teacher, distill/ctm_dsm,
           env/avoiding, sampler/hcp]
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
  - name: Push-T-Sim
    set: {env.type: pusht, env.pusht.obs: state, collect.episodes: 200}
methods:
  - {name: DP-ddpm, set: {sampler: {type: ddpm, num_inference_steps: 0}}}
  - {name: DP-ddim, set: {sampler: {type: ddim, num_inference_steps: 50, eta: 0.0}}}
  - {name: HCP w/o t_s*, set: {sampler: {type: hcp, num_inference_steps: 0, prefix_steps: 5}}}
  - {name: HCP, set: {sampler: {type: hcp, num_inference_steps: 0, prefix_steps: 25}}}
  - {name: HCP t_s* auto, set: {sampler: {type: hcp, num_inference_steps: 0, prefix_steps: auto}}}
