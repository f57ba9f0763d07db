# The floor of HCP at its t_s: the same 25-step ancestral prefix of the teacher, then the teacher's
# one-step x0_hat (Tweedie's posterior mean) — what a pure denoiser returns (NFE 26). Needs only
# the teacher.
sampler:
  type: hcp_denoise
  num_inference_steps: 0
  prefix_steps: 25
