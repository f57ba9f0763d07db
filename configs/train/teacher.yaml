# Teacher training as Diffusion Policy (docs/teacher.md, "Training"): AdamW 1e-4, betas
# (0.95, 0.999), weight decay 1e-6, cosine schedule with 500 warm-up steps, EMA (power 0.75,
# max 0.9999), batch 256.
train:
  steps: 20000
  batch_size: 256
  shards: 2            # the batch in 2 shards, one thread each: both cores of a 2-core CPU train
  lr: 1.0e-4
  betas: [0.95, 0.999]
  adam_eps: 1.0e-8
  weight_decay: 1.0e-6
  lr_schedule: cosine
  warmup_steps: 500
  use_ema: true
  ema: {update_after_step: 0, inv_gamma: 1.0, power: 0.75, min_value: 0.0, max_value: 0.9999}
  log_every: 50
  val_every: 1000
  checkpoint_every: 2000
  keep_last: 2
