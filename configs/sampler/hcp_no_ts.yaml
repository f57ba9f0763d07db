# The paper's "HCP w/o t_s*" ablation: a 5-step prefix, then the jump (NFE 6), i.e. jumping long
# before the modes have separated.
sampler:
  type: hcp
  num_inference_steps: 0
  prefix_steps: 5
