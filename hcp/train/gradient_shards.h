// Training on every core (docs/teacher.md, "Training on every core"): the batch of a step is cut
// into `train.shards` (`distill.shards`) equal shards. Each shard's loss and gradient is computed
// by one thread, on its own replica of the networks (shard 0 on the optimizer's own), and the
// gradients are summed in shard order and divided by the shard count. So the result depends on
// the number of shards and never on the number of threads: one thread computes the shards one
// after the other, N threads side by side, and both give the same bits. The shards draw their
// random numbers as one shard does (each from a copy of the step's generator, then cut to its
// rows), so 2 shards match 1 to the order of float sums.
#pragma once

#include <torch/torch.h>

#include <functional>
#include <vector>

#include "hcp/core/runtime.h"
#include "hcp/core/worker_pool.h"

namespace hcp::train {

class GradientShards {
 public:
  /// `shards` >= 1 shards of every step, computed by min(shards, threads) threads with
  /// max(1, threads / workers) intra-op threads each (`threads`: runtime.threads).
  GradientShards(int shards, int threads);

  int count() const { return shards_; }
  int workers() const { return pool_.threads(); }
  int intra_op_threads() const { return intra_; }

  /// Calls fn(s) for every shard s and waits for all of them; fn runs with this object's
  /// intra-op thread count. The first exception thrown is rethrown here.
  void run(const std::function<void(int shard)>& fn);

  /// The gradients of parameters[0] become the mean over the shards of parameters[s]'s (summed
  /// in shard order); those of the other shards are reset. An undefined gradient counts as zero.
  /// With a `pool`, the parameters are summed side by side (the same bits: each sum is its own).
  static void reduce(const std::vector<std::vector<torch::Tensor>>& parameters,
                     WorkerPool* pool = nullptr);

  /// The shards' threads, for the per-parameter work between two steps (the reduction, the
  /// optimizer step, the EMA update); nullptr with one thread.
  WorkerPool* pool() { return pool_.threads() > 1 ? &pool_ : nullptr; }

 private:
  int shards_;
  int intra_;
  WorkerPool pool_;
};

}  // namespace hcp::train
