# HCP with CTM's gamma-sampling after the first jump: re-noise to each chain time and jump again
# (NFE = prefix_steps + 1 + len(chain_times)).
sampler:
  type: hcp_chain
  num_inference_steps: 0
  prefix_steps: 25
  hcp_chain:   # the keys of type hcp_chain
    chain_times: [30, 15]
    gamma: 1.0
