# Consistency distillation with the defaults of docs/method.md: the student regresses onto the
# teacher's own probability-flow ODE endpoint (u = 0, DDIM, at most 8 solver steps) from windows
# around every jump time the experiment uses, with the gradient on the noisy branch (CM / CTM /
# CP's direction) and L_DSM only at low noise (t < 0.1 K), where it cannot average the modes.
distill:
  steps: 5000
  batch_size: 256
  lr: 1.0e-4
  warmup_steps: 500
  alpha: 1.0
  beta: 1.0
  dsm_below: 0.1
  ctm_gradient: noisier
  target_decay: 0.0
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
