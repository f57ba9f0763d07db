# Consistency distillation with the defaults of docs/method.md: the student regresses onto the
# ceiling's map (u = 0: the teacher's clipped DDIM over every grid step, clamped) from windows
# below every jump time the experiment's samplers declare, on the teacher's trajectories made once
# from those samplers' own starts (targets: trajectories), with the gradient on the noisy branch
# (CM / CTM / CP's direction). targets: forward keeps the targets of before (the forward process,
# at most 8 unclipped DDIM strides) and with them L_DSM at low noise (t < 0.1 K).
distill:
  steps: 5000
  batch_size: 256
  shards: 2            # as train.shards: both cores of a 2-core CPU train
  lr: 1.0e-4
  warmup_steps: 500
  alpha: 1.0
  beta: 1.0
  dsm_below: 0.1
  ctm_gradient: noisier
  target_decay: 0.0
  targets: trajectories
  trajectories: 4096
  trajectory_batch: 256
  solver: ddim
  ode_steps: 8
  to_zero_share: 1.0
  t_sampling: windows
  jump_windows: experiment
  window_half_width: 3
  window_share: 0.9
  weighting: cout
  metric: mse
  log_every: 50
  val_every: 500
  checkpoint_every: 1000
