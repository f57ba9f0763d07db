#include "hcp/train/data_parallel.h"

#include <spdlog/spdlog.h>

#include "hcp/core/error.h"
#include "hcp/core/logging.h"

namespace hcp::train {

BatchShard DataParallel::shard(std::int64_t batch, const std::string& batch_key, int part,
                               int parts, const std::string& shards_key) const {
  const std::int64_t world = world_size();
  const std::int64_t pieces = world * parts;
  if (pieces == 1) return {};
  if (batch % pieces != 0) {
    std::string over = world > 1 ? std::to_string(world) + " ranks" : "";
    if (parts > 1) {
      over += (over.empty() ? "" : " x ") + std::to_string(parts) + " gradient shards (" +
              shards_key + ")";
    }
    throw ConfigError(batch_key + " = " + std::to_string(batch) + " does not divide evenly over " +
                      over + " (the batch is the global batch: give a multiple of " +
                      std::to_string(pieces) + ")");
  }
  const std::int64_t per_piece = batch / pieces;
  const std::int64_t index = rank() * parts + part;
  return {index * per_piece, (index + 1) * per_piece};
}

void DataParallel::broadcast(const std::vector<torch::nn::Module*>& modules) const {
  if (!distributed()) return;
  std::vector<torch::Tensor> tensors;
  for (torch::nn::Module* m : modules) {
    if (m == nullptr) continue;
    for (const auto& p : m->parameters()) tensors.push_back(p);
    for (const auto& b : m->buffers()) tensors.push_back(b);
  }
  group->broadcast(tensors);
}

RunDir DataParallel::open_run(const std::function<RunDir()>& open_main) const {
  if (!distributed()) return open_main();
  RunDir run;
  if (is_main()) run = open_main();
  run.path = group->broadcast_string(run.path.string());
  if (!is_main()) {
    log_to_file(run.path / ("log.rank" + std::to_string(rank()) + ".txt"));
    spdlog::info("rank {} of {}: run folder {} (rank 0 writes it)", rank(), world_size(),
                 run.path.string());
  }
  return run;
}

void DataParallel::install(TrainingLoopHooks& hooks,
                           const std::vector<torch::Tensor>& parameters) const {
  if (!distributed()) return;
  const std::shared_ptr<distributed::ProcessGroup> g = group;
  hooks.average = [g](const std::vector<torch::Tensor>& tensors) { g->average(tensors); };
  if (!verify) return;
  hooks.check_in_sync = [g, parameters](std::int64_t step) {
    const std::vector<std::int64_t> hashes = g->all_gather(distributed::fingerprint(parameters));
    for (size_t r = 1; r < hashes.size(); ++r) {
      if (hashes[r] != hashes[0]) {
        throw Error("runtime.dist_verify: after step " + std::to_string(step + 1) + " rank " +
                    std::to_string(r) + "'s parameters differ from rank 0's");
      }
    }
  };
}

TrainingLoopResult DataParallel::run_loop(const TrainSettings& settings, TrainingLoopSpec spec,
                                          torch::optim::Optimizer& optimizer,
                                          const std::vector<torch::Tensor>& parameters,
                                          MetricsWriter& metrics, TrainingLoopHooks hooks,
                                          const std::filesystem::path& publish_as) const {
  spec.quiet = !is_main();
  install(hooks, parameters);
  TrainingLoopResult loop =
      run_training_loop(settings, spec, optimizer, parameters, metrics, hooks);
  if (!loop.checkpoint.empty() && is_main()) publish_checkpoint(loop.checkpoint, publish_as);
  return loop;
}

}  // namespace hcp::train
