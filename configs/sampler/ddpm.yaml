# Ancestral DDPM over all K training steps (the teacher as trained).
sampler:
  type: ddpm
  num_inference_steps: 0   # 0 = K
