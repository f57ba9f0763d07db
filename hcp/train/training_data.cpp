#include "hcp/train/training_data.h"

#include <spdlog/spdlog.h>
#include <torch/torch.h>

#include <algorithm>
#include <regex>

#include "hcp/core/error.h"
#include "hcp/core/seeding.h"
#include "hcp/data/dataset_file.h"
#include "hcp/policy/obs_preprocess.h"
#include "hcp/train/adamw_step.h"

namespace fs = std::filesystem;

namespace hcp::train {
namespace {

std::int64_t checkpoint_step(const fs::path& file) {
  static const std::regex pattern(R"(step_(\d+)\.ckpt)");
  std::smatch match;
  const std::string name = file.filename().string();
  return std::regex_match(name, match, pattern) ? std::stoll(match[1]) : -1;
}

}  // namespace

TrainingData load_training_data(const data::DatasetSettings& dataset,
                                const policy::DiffusionPolicySettings& policy, std::uint64_t seed) {
  if (dataset.path.empty()) throw ConfigError("dataset.path: required for training");
  const data::DatasetFile file = data::DatasetFile::open(dataset.path);
  TrainingData out;
  const data::DatasetLayout layout = file.layout();
  out.shape = policy::resolve_policy_shape(policy.shape_meta, &layout, dataset.obs_keys);
  out.episodes = file.read_all();
  for (auto& e : out.episodes) {  // keep only the keys the policy sees
    std::map<std::string, at::Tensor> kept;
    for (const auto& spec : out.shape.obs) kept[spec.name] = e.obs.at(spec.name);
    e.obs = std::move(kept);
  }
  const data::EpisodeSplit split = data::split_episodes(
      static_cast<int>(out.episodes.size()), dataset.val_ratio, dataset.max_train_episodes, seed);
  data::SequenceSettings seq;
  seq.horizon = static_cast<int>(policy.horizon);
  seq.n_obs_steps = static_cast<int>(policy.n_obs_steps);
  seq.n_action_steps = static_cast<int>(policy.n_action_steps);
  out.train = std::make_unique<data::SequenceSampler>(out.episodes, split.train, seq);
  if (!split.val.empty())
    out.val = std::make_unique<data::SequenceSampler>(out.episodes, split.val, seq);
  spdlog::info("dataset {}: {} episodes ({} train, {} validation), {} training windows",
               dataset.path, out.episodes.size(), split.train.size(), split.val.size(),
               out.train->size());
  return out;
}

at::Generator step_generator(std::uint64_t seed, const std::string& tag, std::int64_t k) {
  const std::uint64_t s = derive_seed(seed, tag + "." + std::to_string(k));
  seed_torch(s);
  return policy::make_generator(s);
}

data::SequenceBatch draw_batch(const data::SequenceSampler& windows, std::int64_t batch,
                               at::Generator& g, const BatchShard& shard) {
  const torch::Tensor idx =
      shard.of(torch::randint(static_cast<std::int64_t>(windows.size()), {batch}, g, torch::kInt64))
          .contiguous();
  const std::int64_t* first = idx.data_ptr<std::int64_t>();
  return windows.batch(std::vector<std::int64_t>(first, first + idx.numel()));
}

std::vector<fs::path> run_checkpoints(const fs::path& folder) {
  std::vector<fs::path> files;
  std::error_code ec;
  if (!fs::is_directory(folder, ec)) return files;
  for (const auto& entry : fs::directory_iterator(folder, ec)) {
    if (checkpoint_step(entry.path()) >= 0) files.push_back(entry.path());
  }
  std::sort(files.begin(), files.end(), [](const fs::path& a, const fs::path& b) {
    return checkpoint_step(a) < checkpoint_step(b);
  });
  return files;
}

void prune_checkpoints(const fs::path& folder, std::int64_t keep_last) {
  auto files = run_checkpoints(folder);
  while (static_cast<std::int64_t>(files.size()) > keep_last) {
    std::error_code ec;
    fs::remove(files.front(), ec);
    files.erase(files.begin());
  }
}

void publish_checkpoint(const fs::path& checkpoint, const fs::path& stable) {
  const fs::path temporary = stable.parent_path() / ("." + stable.filename().string() + ".tmp");
  std::error_code ec;
  fs::remove(temporary, ec);
  fs::create_hard_link(checkpoint, temporary, ec);
  if (ec) fs::copy_file(checkpoint, temporary, fs::copy_options::overwrite_existing);
  fs::rename(temporary, stable);
}

void throw_diverged(const std::string& what, std::int64_t step, double loss,
                    const std::string& lr_key, const std::filesystem::path& last_good) {
  throw Error(what + " stopped at step " + std::to_string(step) + ": the loss is " +
              std::to_string(loss) + " (diverged; try a lower " + lr_key + "). " +
              (last_good.empty() ? std::string("No checkpoint was written yet.")
                                 : "The last good checkpoint is " + last_good.string()));
}

void optimizer_update(torch::optim::Optimizer& optimizer,
                      const std::vector<torch::Tensor>& parameters, double grad_clip,
                      const AverageOverRanks& average, WorkerPool* pool) {
  if (average) {
    std::vector<torch::Tensor> grads;
    for (const auto& p : parameters) grads.push_back(p.grad());
    average(grads);
  }
  if (grad_clip > 0) torch::nn::utils::clip_grad_norm_(parameters, grad_clip);
  if (auto* adamw = dynamic_cast<torch::optim::AdamW*>(&optimizer)) {
    adamw_step(*adamw, pool);  // optimizer.step()'s bits, side by side on the pool's threads
  } else {
    optimizer.step();
  }
}

}  // namespace hcp::train
