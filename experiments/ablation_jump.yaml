# Issue 30's candidates for the high-noise jumps, each at the quickstart's budget, teacher and
# seeds (docs/method.md, "Measured: issue 30"); it reuses the quickstart's dataset, teacher and the
# bounds' evaluations (run.stages_of: quickstart), and distils one student per variant:
#   build/hcp run experiments/ablation_jump.yaml                          # exact targets, no relabel
#   build/hcp run experiments/ablation_jump.yaml distill.targets=forward  # the old targets, no relabel
#   build/hcp run experiments/quickstart.yaml distill.targets=forward    # the old targets, relabelled
name: ablation_jump
description: the jump from t = 74 and t = 79 without the relabel (Avoiding-Sim)
defaults: [quickstart.yaml]
run:
  stages_of: quickstart
tasks:
  - {name: Avoiding-Sim}
methods:
  - {name: HCP w/o t_s*, set: {sampler: {type: hcp, num_inference_steps: 0, prefix_steps: 5}}}
  - {name: HCP, set: {sampler: {type: hcp, num_inference_steps: 0, prefix_steps: 25}}}
  - {name: Consistency, set: {sampler: {type: consistency}}}
  - {name: HCP ODE ceiling, set: {sampler: {type: hcp_ode, num_inference_steps: 0, prefix_steps: 25}}}
  - {name: HCP denoiser floor, set: {sampler: {type: hcp_denoise, num_inference_steps: 0, prefix_steps: 25}}}
  - {name: HCP w/o t_s* ODE ceiling, set: {sampler: {type: hcp_ode, num_inference_steps: 0, prefix_steps: 5}}}
  - {name: HCP w/o t_s* denoiser floor, set: {sampler: {type: hcp_denoise, num_inference_steps: 0, prefix_steps: 5}}}
  - {name: Consistency ODE ceiling, set: {sampler: {type: hcp_ode, num_inference_steps: 0, prefix_steps: 0}}}
  - {name: Consistency denoiser floor, set: {sampler: {type: hcp_denoise, num_inference_steps: 0, prefix_steps: 0}}}
