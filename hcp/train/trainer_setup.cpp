#include "hcp/train/trainer_setup.h"

#include <spdlog/spdlog.h>

#include "hcp/core/error.h"
#include "hcp/models/unet_layers.h"
#include "hcp/train/teacher_trainer.h"

namespace hcp::train {

void require_fp32_training(const policy::DiffusionPolicySettings& policy) {
  if (policy.unet.weights != models::WeightPrecision::fp32) {
    throw ConfigError(
        "policy.unet.weights: bf16 is for inference (hcp eval, bench, export); training needs "
        "fp32");
  }
}

std::vector<BatchShard> gradient_batch_shards(const DataParallel& parallel, const TrainSettings& ts,
                                              const std::string& section) {
  const int n_shards = static_cast<int>(ts.shards);
  std::vector<BatchShard> shards;
  for (int s = 0; s < n_shards; ++s) {
    shards.push_back(
        parallel.shard(ts.batch_size, section + ".batch_size", s, n_shards, section + ".shards"));
  }
  return shards;
}

torch::optim::AdamWOptions adamw_options(const TrainSettings& ts) {
  return torch::optim::AdamWOptions(ts.lr)
      .betas({ts.betas[0], ts.betas[1]})
      .eps(ts.adam_eps)
      .weight_decay(ts.weight_decay);
}

void freeze_module(torch::nn::Module& module) {
  module.eval();
  for (auto& p : module.parameters()) p.set_requires_grad(false);
}

void check_resume_checkpoint(const policy::Checkpoint& checkpoint,
                             const std::filesystem::path& path, const std::string& kind,
                             const std::string& cannot_resume, const std::string& made_on,
                             const std::string& shape_json) {
  if (checkpoint.info().kind != kind) {
    throw Error(path.string() + ": a " + checkpoint.info().kind + " checkpoint cannot resume " +
                cannot_resume);
  }
  if (checkpoint.info().shape_json != shape_json) {
    throw Error(path.string() + ": " + made_on + " on observations/actions " +
                checkpoint.info().shape_json + " but this config and dataset give " + shape_json);
  }
}

TrainerRun open_trainer_run(const DataParallel& parallel, const std::function<RunDir()>& open_run,
                            const RunDir& run, std::int64_t start) {
  RunDir dir = parallel.open_run([&] { return open_run ? open_run() : run; });
  MetricsWriter metrics(parallel.is_main() ? dir.metrics() : std::filesystem::path());
  if (start > 0) metrics.restore("step", static_cast<double>(start));
  return {std::move(dir), std::move(metrics)};
}

std::filesystem::path save_trainer_checkpoint(const DataParallel& parallel, const RunDir& run,
                                              const policy::CheckpointContents& contents,
                                              const policy::CheckpointInfo& info,
                                              std::int64_t keep_last) {
  const std::filesystem::path path = checkpoint_path(run, info.step);
  if (!parallel.is_main()) return path;  // only rank 0 writes
  policy::save_checkpoint(path, contents, info);
  prune_checkpoints(path.parent_path(), keep_last);
  return path;
}

void log_shard_layout(const TrainSettings& ts, const DataParallel& parallel,
                      const GradientShards& gradient_shards,
                      const policy::DiffusionPolicySettings& policy, std::int64_t unet_input_dim,
                      c10::Device device, const char* unit) {
  const int n_shards = static_cast<int>(ts.shards);
  if (n_shards > 1) {
    spdlog::info("{} gradient shards of {} {} on {} thread(s), {} intra-op thread(s) each",
                 n_shards, ts.batch_size / n_shards / parallel.world_size(), unit,
                 gradient_shards.workers(), gradient_shards.intra_op_threads());
  }
  if (device.is_cpu()) {
    spdlog::info("kernels: {}", models::describe_unet_kernels(
                                    policy.unet, unet_input_dim, policy.horizon,
                                    ts.batch_size / n_shards / parallel.world_size(), true));
  }
}

}  // namespace hcp::train
