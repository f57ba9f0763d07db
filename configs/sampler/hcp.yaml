# HCP (the paper's Sec. IV): a 25-step ancestral DDPM prefix of the teacher down to t_s, then one
# consistency jump (NFE 26 with the paper's K = 80).
sampler:
  type: hcp
  num_inference_steps: 0   # the teacher's chain: 0 = K
  prefix_steps: 25
