#include "hcp/eval/rollout_runner.h"

#include <ATen/CPUGeneratorImpl.h>
#include <torch/torch.h>

#include <algorithm>
#include <chrono>
#include <string>

#include "hcp/core/error.h"
#include "hcp/core/runtime.h"
#include "hcp/core/seeding.h"
#include "hcp/core/worker_pool.h"
#include "hcp/eval/obs_history.h"
#include "hcp/policy/policy.h"

namespace hcp::eval {
namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

// One env and the episode it is running.
struct Slot {
  std::unique_ptr<task::Env> env;
  ObsHistory history;
  EpisodeRecord record;
  bool active = false;  ///< running an episode
  bool ended = false;   ///< its episode ended during the last chunk
  bool video = false;   ///< keep frames of this episode
  Clock::time_point started;
};

// The low-dim keys of an observation (what records keep).
task::Observation low_dim(const task::Observation& obs) {
  task::Observation kept;
  for (const auto& [key, array] : obs) {
    if (array.shape.size() == 1) kept.emplace(key, array);
  }
  return kept;
}

std::int64_t element_count(const std::vector<std::int64_t>& shape) {
  std::int64_t n = 1;
  for (const std::int64_t d : shape) n *= d;
  return n;
}

// obs[key] [B, To, shape...] float from the histories of the active slots (in slot order).
policy::ObsBatch stack_history(const std::vector<Slot*>& slots, int n_obs_steps) {
  policy::ObsBatch batch;
  const task::Observation& reference = slots.front()->history.at(0);
  const auto B = static_cast<std::int64_t>(slots.size());
  for (const auto& [key, array] : reference) {
    std::vector<std::int64_t> sizes{B, n_obs_steps};
    sizes.insert(sizes.end(), array.shape.begin(), array.shape.end());
    torch::Tensor tensor = torch::empty(sizes, torch::kFloat32);
    const std::int64_t per_step = element_count(array.shape);
    float* out = tensor.data_ptr<float>();
    for (std::int64_t b = 0; b < B; ++b) {
      for (int k = 0; k < n_obs_steps; ++k) {
        const task::ObsArray& step = slots[b]->history.at(k).at(key);
        HCP_CHECK(static_cast<std::int64_t>(step.data.size()) == per_step,
                  "observation '" << key << "' changed size within a rollout");
        std::copy(step.data.begin(), step.data.end(), out + (b * n_obs_steps + k) * per_step);
      }
    }
    batch.emplace(key, tensor);
  }
  return batch;
}

// The state of one run_rollouts call: the slots, the next episode to start and the result.
class RolloutLoop {
 public:
  RolloutLoop(const RolloutTask& task, const PolicyChunking& chunking,
              const RolloutSettings& settings)
      : task_(task), chunking_(chunking), settings_(settings) {
    const int num_slots = std::min(settings.num_envs, settings.episodes);
    slots_.resize(static_cast<std::size_t>(num_slots));
    for (Slot& slot : slots_) {
      slot.env = task.make_env();
      if (!slot.env) throw Error("rollouts: the env factory returned nothing");
      slot.history = ObsHistory(chunking.n_obs_steps);
    }
    const int env_limit = slots_.front().env->max_steps();
    step_limit_ = settings.max_steps > 0 ? std::min(settings.max_steps, env_limit) : env_limit;
    result_.scored = slots_.front().env->reward_is_score();
    result_.episodes.resize(static_cast<std::size_t>(settings.episodes));
  }

  int num_slots() const { return static_cast<int>(slots_.size()); }

  RolloutResult run(policy::Policy& policy, WorkerPool& pool, at::Generator& generator) {
    for (Slot& slot : slots_) start_episode(slot);
    for (;;) {
      std::vector<Slot*> active;
      for (Slot& slot : slots_) {
        if (slot.active) active.push_back(&slot);
      }
      if (active.empty()) break;
      step_active(active, policy, pool, generator);
      for (Slot* slot : active) {
        if (slot->ended) finish_episode(*slot);
      }
    }
    return std::move(result_);
  }

 private:
  void start_episode(Slot& slot) {
    slot.record = EpisodeRecord{};
    slot.record.index = next_episode_++;
    slot.record.seed = derive_seed(settings_.seed, "episode." + std::to_string(slot.record.index));
    slot.video = std::find(settings_.video_episodes.begin(), settings_.video_episodes.end(),
                           slot.record.index) != settings_.video_episodes.end();
    slot.started = Clock::now();
    const task::Observation first = slot.env->reset(slot.record.seed);
    slot.history.reset(first);
    slot.record.observations.push_back(low_dim(first));
    if (slot.video) {
      task::Image frame = slot.env->render();
      slot.video = !frame.empty();  // an env without a renderer: no video
      if (slot.video) slot.record.frames.push_back(std::move(frame));
    }
    slot.active = true;
    slot.ended = false;
  }

  // One batched policy call for the active slots, then each slot's actions in its env.
  void step_active(const std::vector<Slot*>& active, policy::Policy& policy, WorkerPool& pool,
                   at::Generator& generator) {
    const policy::ObsBatch batch = stack_history(active, chunking_.n_obs_steps);
    const Clock::time_point call_start = Clock::now();
    const policy::PolicyOutput out = policy.predict_action(batch, generator);
    const torch::Tensor actions = out.action.to(torch::kCPU, torch::kFloat32).contiguous();
    const double latency_ms = 1000.0 * seconds_since(call_start);
    const auto B = static_cast<std::int64_t>(active.size());
    if (actions.dim() != 3 || actions.size(0) != B) {
      throw Error("rollouts: the policy returned actions of shape " +
                  std::to_string(actions.dim()) + "-d for a batch of " + std::to_string(B) +
                  " (expected [B, Ta, Da])");
    }
    result_.call_latency_ms.push_back(latency_ms);
    result_.call_batch.push_back(static_cast<int>(B));
    const std::int64_t chunk_steps = actions.size(1);
    const std::int64_t dim = actions.size(2);
    const float* data = actions.data_ptr<float>();
    for (Slot* slot : active) {
      slot->record.call_latency_ms.push_back(latency_ms);
      slot->record.policy_calls += 1;
      slot->record.nfe += out.nfe;
    }
    pool.parallel_for(active.size(), [&](std::size_t b) {
      execute(*active[b], data + static_cast<std::int64_t>(b) * chunk_steps * dim, chunk_steps,
              dim);
    });
  }

  // Executes up to Ta actions of `chunk` ([Ta', Da] floats) in one slot's env.
  void execute(Slot& slot, const float* chunk, std::int64_t chunk_steps, std::int64_t dim) {
    EpisodeRecord& rec = slot.record;
    const std::int64_t steps = std::min<std::int64_t>(chunk_steps, chunking_.n_action_steps);
    for (std::int64_t k = 0; k < steps; ++k) {
      std::vector<float> action(chunk + k * dim, chunk + (k + 1) * dim);
      task::StepResult step = slot.env->step(action);
      rec.actions.push_back(std::move(action));
      rec.steps += 1;
      rec.max_reward = rec.steps == 1 ? step.reward : std::max(rec.max_reward, step.reward);
      rec.reward += step.reward;
      rec.observations.push_back(low_dim(step.obs));
      slot.history.push(step.obs);
      if (slot.video) rec.frames.push_back(slot.env->render());
      if (step.done || rec.steps >= step_limit_) {
        rec.success = step.success;
        rec.timed_out = !step.done;
        rec.last_info = std::move(step.info);
        slot.ended = true;
        break;
      }
    }
    if (slot.ended) {
      rec.trace = slot.env->trace();
      if (task_.labeller != nullptr) rec.mode = task_.labeller->label(rec.observations);
      rec.wall_s = seconds_since(slot.started);
    }
  }

  // Files an ended episode under its index and starts the next one in its slot, if any is left.
  void finish_episode(Slot& slot) {
    const int index = slot.record.index;
    result_.episodes[static_cast<std::size_t>(index)] = std::move(slot.record);
    slot.active = false;
    ++finished_;
    if (task_.on_episode) task_.on_episode(finished_, settings_.episodes);
    if (next_episode_ < settings_.episodes) start_episode(slot);
  }

  const RolloutTask& task_;
  const PolicyChunking& chunking_;
  const RolloutSettings& settings_;
  std::vector<Slot> slots_;
  int step_limit_ = 0;
  int next_episode_ = 0;
  int finished_ = 0;
  RolloutResult result_;
};

}  // namespace

RolloutResult run_rollouts(const RolloutTask& task, policy::Policy& policy,
                           const PolicyChunking& chunking, const RolloutSettings& settings) {
  if (!task.make_env) throw Error("rollouts: no env factory given");
  if (chunking.n_obs_steps < 1 || chunking.n_action_steps < 1) {
    throw Error("rollouts: n_obs_steps and n_action_steps must be >= 1");
  }
  torch::NoGradGuard no_grad;
  const Clock::time_point run_start = Clock::now();
  RolloutLoop loop(task, chunking, settings);
  const int threads =
      settings.threads > 0 ? settings.threads : std::min(loop.num_slots(), available_cores());
  WorkerPool pool(threads);
  at::Generator generator =
      at::detail::createCPUGenerator(derive_seed(settings.seed, "policy.noise"));
  RolloutResult result = loop.run(policy, pool, generator);
  result.wall_s = seconds_since(run_start);
  return result;
}

}  // namespace hcp::eval
