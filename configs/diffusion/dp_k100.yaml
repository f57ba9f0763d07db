# Diffusion Policy's noise scheduler: DDPM with K = 100 training and inference steps.
policy:
  noise_scheduler:
    num_train_timesteps: 100
    beta_schedule: squaredcos_cap_v2
    clip_sample: true
    prediction_type: epsilon
    variance_type: fixed_small
sampler:
  type: ddpm
  num_inference_steps: 100
