# The teacher-only check of the affine relabel (docs/method.md, "The jump from high noise"):
# does the teacher's own clipped DDIM from a relabelled x_{t_c} do what its DDIM from the
# original x_t does? From x_{K-1} (the Consistency row's start) and from the 5-step prefix's x_74
# (HCP w/o t_s*'s), for t_c in {74, 65, 54}, beside the unrelabelled ceilings and the floors, at
# the same seeds. No student is involved; it reuses the quickstart's dataset and teacher.
#   build/hcp run experiments/relabel_check.yaml
name: relabel_check
description: the teacher's ODE from relabelled x_{t_c} against its ODE from x_t (Avoiding-Sim)
defaults: [quickstart.yaml]
run:
  stages_of: quickstart
tasks:
  - {name: Avoiding-Sim}
methods:
  - {name: ODE from x_79, set: {sampler: {type: hcp_ode, num_inference_steps: 0, prefix_steps: 0}}}
  - {name: ODE from x_79 relabelled to 74, set: {sampler: {type: hcp_ode, num_inference_steps: 0, prefix_steps: 0, relabel_to: 74}}}
  - {name: ODE from x_79 relabelled to 65, set: {sampler: {type: hcp_ode, num_inference_steps: 0, prefix_steps: 0, relabel_to: 65}}}
  - {name: ODE from x_79 relabelled to 54, set: {sampler: {type: hcp_ode, num_inference_steps: 0, prefix_steps: 0, relabel_to: 54}}}
  - {name: denoiser at x_79, set: {sampler: {type: hcp_denoise, num_inference_steps: 0, prefix_steps: 0}}}
  - {name: ODE from x_74, set: {sampler: {type: hcp_ode, num_inference_steps: 0, prefix_steps: 5}}}
  - {name: ODE from x_74 relabelled to 65, set: {sampler: {type: hcp_ode, num_inference_steps: 0, prefix_steps: 5, relabel_to: 65}}}
  - {name: ODE from x_74 relabelled to 54, set: {sampler: {type: hcp_ode, num_inference_steps: 0, prefix_steps: 5, relabel_to: 54}}}
  - {name: denoiser at x_74, set: {sampler: {type: hcp_denoise, num_inference_steps: 0, prefix_steps: 5}}}
  - {name: denoiser at x_74 relabelled to 54, set: {sampler: {type: hcp_denoise, num_inference_steps: 0, prefix_steps: 5, relabel_to: 54}}}
