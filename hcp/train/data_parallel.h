// Data-parallel training for both trainers (docs/distributed.md): each rank computes an equal
// shard of the global batch, drawn as one process draws it (so one rank reproduces today's runs,
// and N ranks the same steps up to the order of float sums); the gradients and the step's loss
// values are averaged over the ranks before the update; the parameters start from rank 0's; only
// rank 0 writes the run folder, and the others log to log.rank<k>.txt in it.
#pragma once

#include <torch/torch.h>

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "hcp/core/run_dir.h"
#include "hcp/distributed/process_group.h"
#include "hcp/train/training_data.h"
#include "hcp/train/training_loop.h"

namespace hcp::train {

struct DataParallel {
  std::shared_ptr<distributed::ProcessGroup> group;  ///< null: one process
  bool verify = false;  ///< runtime.dist_verify: compare a parameter hash after every step

  int rank() const { return group ? group->rank() : 0; }
  int world_size() const { return group ? group->world_size() : 1; }
  bool is_main() const { return rank() == 0; }
  bool distributed() const { return world_size() > 1; }

  /// The rows of a global batch that gradient shard `part` of `parts` of this rank computes
  /// (parts = train.shards; rank r's shards are r * parts .. r * parts + parts - 1 of
  /// world * parts); throws ConfigError naming `batch_key`, the ranks and `shards_key` when the
  /// batch does not divide evenly.
  BatchShard shard(std::int64_t batch, const std::string& batch_key, int part = 0, int parts = 1,
                   const std::string& shards_key = "") const;

  /// Rank 0's parameters and buffers of each module on every rank (at start and on resume).
  void broadcast(const std::vector<torch::nn::Module*>& modules) const;

  /// The run folder: rank 0 opens it (`open_main`), the others learn its path and log to
  /// log.rank<k>.txt there (they write nothing else in it).
  RunDir open_run(const std::function<RunDir()>& open_main) const;

  /// Sets the loop's hooks for the ranks: average, check_in_sync over `parameters`.
  void install(TrainingLoopHooks& hooks, const std::vector<torch::Tensor>& parameters) const;

  /// run_training_loop with the ranks' hooks (install) and only
  /// rank 0's progress line; rank 0 then publishes the last checkpoint as `publish_as`.
  /// `hooks.save` writes on rank 0 only, but returns the checkpoint's path on every rank, so a
  /// divergence error names the last good checkpoint everywhere.
  TrainingLoopResult run_loop(const TrainSettings& settings, TrainingLoopSpec spec,
                              torch::optim::Optimizer& optimizer,
                              const std::vector<torch::Tensor>& parameters, MetricsWriter& metrics,
                              TrainingLoopHooks hooks,
                              const std::filesystem::path& publish_as) const;
};

}  // namespace hcp::train
