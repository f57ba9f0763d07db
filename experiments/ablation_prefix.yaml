# The switch-time ablation (the paper's Sec. IV-C): HCP with prefixes of 0..40 ancestral teacher
# steps before the jump, as a sweep; success and entropy against NFE in figures/sweep_*.png.
# It composes the quickstart and reuses the quickstart's stages (run.stages_of): after
# `scripts/run.sh` the dataset, teacher and switch time are reused on Avoiding-Sim. The student is
# its own: with distill.t_sampling: windows it is trained around the jump time of every sweep
# point (docs/method.md), which the quickstart's student is not. Push-T-Sim is not in the
# quickstart: its dataset, teacher and student (quickstart-sized) are made here. For the paper's settings compose table1_sim.yaml and
# set run.stages_of: table1_sim.
#   build/hcp run experiments/ablation_prefix.yaml
#   build/hcp run experiments/ablation_prefix.yaml sampler.prefix_steps=[0,5,10,15,20,25,30]
name: ablation_prefix
description: HCP prefix length (switch time) ablation on Avoiding-Sim and Push-T-Sim
defaults: [quickstart.yaml]
run:
  stages_of: quickstart
tasks:
  - {name: Avoiding-Sim}
  - name: Push-T-Sim   # 200 scripted demos, DP's keypoint observations (as quickstart_pusht)
    set: {env.type: pusht, env.pusht.obs: keypoints, dataset.obs_keys: [keypoints],
          collect.episodes: 200}
methods:
  - {name: DP-ddpm, set: {sampler: {type: ddpm, num_inference_steps: 0}}}
  - {name: HCP, set: {sampler: {type: hcp, num_inference_steps: 0}}}
sweep:
  method: HCP
  sampler:
    prefix_steps: [0, 5, 10, 15, 20, 25, 30, 40]
