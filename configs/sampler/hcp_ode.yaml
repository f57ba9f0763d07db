# The ceiling of HCP at its t_s: the same 25-step ancestral prefix of the teacher, then the
# teacher's own deterministic DDIM (eta = 0) down to 0 — what a perfect consistency student returns
# (NFE = K with K = 80). Needs only the teacher.
sampler:
  type: hcp_ode
  num_inference_steps: 0
  prefix_steps: 25
