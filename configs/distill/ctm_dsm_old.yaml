# The distillation defaults before the consistency rework (docs/method.md, "Old vs new"), for the
# ablation: adjacent grid pairs with the gradient on the less noisy branch, t uniform on the grid,
# the c_out weighting and L_DSM everywhere with the same weight as L_CTM. Compose it after
# distill/ctm_dsm, e.g. `defaults: [quickstart.yaml, distill/ctm_dsm_old]`.
distill:
  targets: forward     # the forward process and the ODE per batch (with L_DSM)
  beta: 1.0
  dsm_below: 1.0
  ctm_gradient: less_noisy
  ode_steps: 1
  to_zero_share: 0.0
  max_gap: 1
  t_sampling: uniform
  weighting: cout
