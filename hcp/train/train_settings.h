// The `train:` section: optimizer, schedule, EMA, logging, validation and checkpoints
// (docs/teacher.md, "Training").
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "hcp/core/settings_io.h"
#include "hcp/models/ema_settings.h"

namespace hcp::train {

struct TrainSettings {
  std::int64_t steps = 1000;      ///< optimizer steps in all
  std::int64_t batch_size = 256;  ///< windows per step
  /// Equal shards a step's batch is cut into, one thread each (gradient_shards.h): all cores
  /// train, and the result depends on the shard count, not on runtime.threads.
  std::int64_t shards = 1;
  double lr = 1e-4;                        ///< AdamW peak learning rate (DP)
  std::vector<double> betas{0.95, 0.999};  ///< AdamW betas (DP)
  double adam_eps = 1e-8;                  ///< AdamW epsilon
  double weight_decay = 1e-6;              ///< AdamW weight decay (DP)
  std::string lr_schedule = "cosine";      ///< cosine (with linear warm-up, DP) | constant
  std::int64_t warmup_steps = 500;         ///< linear warm-up steps (DP: 500)
  double grad_clip = 0.0;                  ///< max gradient norm; 0 = no clipping (DP's default)
  bool use_ema = true;                     ///< keep an EMA copy (used for sampling, as in DP)
  models::EmaSettings ema;                 ///< DP's EMA decay schedule
  std::int64_t log_every = 10;             ///< steps per metrics.csv row (mean loss over them)
  std::int64_t val_every = 500;  ///< steps between validation losses (needs dataset.val_ratio > 0)
  std::int64_t val_batches = 4;  ///< batches per validation (fixed, seeded)
  std::int64_t checkpoint_every = 1000;  ///< steps between checkpoints (and one at the end)
  std::int64_t keep_last = 2;            ///< checkpoints kept in the run folder
};

template <class V>
void visit_fields(V& v, TrainSettings& s) {
  v.field("steps", s.steps, Rule().min(1));
  v.field("batch_size", s.batch_size, Rule().min(1));
  v.field("shards", s.shards, Rule().min(1).max(256));
  v.field("lr", s.lr, Rule().min(0));
  v.field("betas", s.betas);
  v.field("adam_eps", s.adam_eps, Rule().min(0));
  v.field("weight_decay", s.weight_decay, Rule().min(0));
  v.field("lr_schedule", s.lr_schedule, Rule().one_of({"cosine", "constant"}));
  v.field("warmup_steps", s.warmup_steps, Rule().min(0));
  v.field("grad_clip", s.grad_clip, Rule().min(0));
  v.field("use_ema", s.use_ema);
  v.section("ema", s.ema);
  v.field("log_every", s.log_every, Rule().min(1));
  v.field("val_every", s.val_every, Rule().min(1));
  v.field("val_batches", s.val_batches, Rule().min(1));
  v.field("checkpoint_every", s.checkpoint_every, Rule().min(1));
  v.field("keep_last", s.keep_last, Rule().min(1));
}

/// Learning-rate factor at optimizer step `step` (0-based), as diffusers'
/// get_cosine_schedule_with_warmup that DP uses: step / warmup during warm-up (so 0 at step 0),
/// then 0.5 (1 + cos(pi * progress)), progress = (step - warmup) / (total - warmup).
double lr_factor(const TrainSettings& settings, std::int64_t step);

}  // namespace hcp::train
