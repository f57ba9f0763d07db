# CTM + DSM distillation with the defaults of docs/method.md: alpha = beta = 1, the online student
# under stop-gradient as the CTM target (CP), DDIM as the teacher ODE, t uniform on the grid.
distill:
  steps: 5000
  batch_size: 256
  lr: 1.0e-4
  warmup_steps: 500
  alpha: 1.0
  beta: 1.0
  target_decay: 0.0
  solver: ddim
  t_sampling: uniform
  log_every: 50
  val_every: 500
  checkpoint_every: 1000
