# The quickstart on Push-T-Sim (Box2D): the quickstart's budget-sized teacher, student and methods
# on 200 scripted Push-T demonstrations of both modes, with Diffusion Policy's low-dim observation
# (its 9 block keypoints and the agent, 20 values). Its stages live in the quickstart's folder
# (run.stages_of), so experiments/ablation_prefix.yaml reuses them. Tables give Acc. (coverage >
# 0.95) and DP's Score (mean of each episode's max clip(coverage / 0.95)). docs/envs_pusht.md has
# the measured times and results; experiments/pusht_dp.yaml is the same on DP's human demos.
#   build/hcp run experiments/quickstart_pusht.yaml
name: quickstart_pusht
description: HCP on Push-T-Sim with scripted demos, keypoint observations and short training (CPU budget)
defaults: [quickstart.yaml]
run:
  stages_of: quickstart
dataset:
  obs_keys: [keypoints]
env:                  # also what `hcp eval` and `hcp train` of this file use
  type: pusht
  pusht: {obs: keypoints}
eval:
  episodes: 50        # a Push-T episode without success runs 300 steps: 50 per row fit the budget
tasks:
  - name: Push-T-Sim
    set: {env.type: pusht, env.pusht.obs: keypoints, collect.episodes: 200}
# The quickstart's student rows with their bounds, and DP-ddpm. Left out for the 20-minute budget:
# DP-ddim, HCP t_s* auto (its switch-time stage) and HCP 5+1+1 (experiments/pusht_dp.yaml has them).
methods:
  - {name: DP-ddpm, set: {sampler: {type: ddpm, num_inference_steps: 0}}}          # NFE 80
  - {name: HCP w/o t_s* (t_c = 54), set: {sampler: {type: hcp, num_inference_steps: 0, prefix_steps: 5, relabel_to: 54}}}
  - {name: HCP, set: {sampler: {type: hcp, num_inference_steps: 0, prefix_steps: 25}}}
  - {name: Consistency (t_c = 54), set: {sampler: {type: consistency, relabel_to: 54}}}   # NFE 2
  - {name: HCP ODE ceiling, set: {sampler: {type: hcp_ode, num_inference_steps: 0, prefix_steps: 25}}}
  - {name: HCP denoiser floor, set: {sampler: {type: hcp_denoise, num_inference_steps: 0, prefix_steps: 25}}}
  - {name: HCP w/o t_s* ODE ceiling, set: {sampler: {type: hcp_ode, num_inference_steps: 0, prefix_steps: 5}}}
  - {name: HCP w/o t_s* denoiser floor, set: {sampler: {type: hcp_denoise, num_inference_steps: 0, prefix_steps: 5}}}
  - {name: Consistency ODE ceiling, set: {sampler: {type: hcp_ode, num_inference_steps: 0, prefix_steps: 0}}}
  - {name: Consistency denoiser floor, set: {sampler: {type: hcp_denoise, num_inference_steps: 0, prefix_steps: 0}}}
