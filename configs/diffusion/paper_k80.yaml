# The paper's teacher: DDPM with K = 80 training and inference steps (Sec. V).
policy:
  noise_scheduler:
    num_train_timesteps: 80
    beta_schedule: squaredcos_cap_v2
    clip_sample: true
    prediction_type: epsilon
    variance_type: fixed_small
sampler:
  type: ddpm
  num_inference_steps: 80
