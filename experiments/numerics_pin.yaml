# The pinned digest (docs/reproducibility.md): every stage of the pipeline on tiny sizes under
# runtime.numerics: portable, in well under a minute. `hcp run experiments/numerics_pin.yaml`
# prints "digest <16 hex digits>" and writes digest.json; on any x86-64 CPU with AVX2 and FMA it
# must be the value pinned in test/cli/test_cli_numerics.cpp, whatever the thread count.
name: numerics_pin
description: the whole pipeline on tiny sizes in portable numerics, for its pinned digest
runtime: {device: cpu, threads: auto, seed: 11, numerics: portable}
env: {type: avoiding}
collect: {episodes: 8, seed: 3}
dataset: {obs_keys: [state]}
policy:
  horizon: 8
  n_obs_steps: 2
  n_action_steps: 4
  unet: {down_dims: [16, 32], kernel_size: 3, n_groups: 4, step_embed_dim: 16}
  noise_scheduler: {num_train_timesteps: 20}
train: {steps: 60, batch_size: 32, shards: 2, lr: 3.0e-3, warmup_steps: 5, log_every: 10,
        val_every: 20, checkpoint_every: 20}
distill: {steps: 12, batch_size: 16, shards: 2, warmup_steps: 2, log_every: 4, val_every: 6,
          checkpoint_every: 6}
switch: {samples: 32, observations: 2, k_max: 3, window: 2, grid_points: 64, tau: 0.05,
         eta: 0.99, gamma: 0.9, fallback_prefix: 7}
eval: {episodes: 6, num_envs: 3, max_steps: 40, seed: 5, latency_calls: 0}
tasks: [{name: Avoiding-Sim}]
methods:
  - {name: HCP 5+1, set: {sampler: {type: hcp, prefix_steps: 5}}}
  - {name: HCP t_s* auto, set: {sampler: {type: hcp, prefix_steps: auto}}}
