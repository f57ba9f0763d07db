#include "hcp/experiment/replay_demos.h"

#include <torch/torch.h>

#include <map>
#include <nlohmann/json.hpp>
#include <numeric>
#include <optional>
#include <utility>

#include "envs/env_registry.h"
#include "hcp/core/config.h"
#include "hcp/core/error.h"
#include "hcp/core/quantile.h"
#include "hcp/data/dataset_file.h"

namespace hcp::experiment {
namespace {

// Row `t` of every obs key as an env observation (float keys only).
task::Observation observation_at(const data::Episode& episode, std::int64_t t) {
  task::Observation obs;
  for (const auto& [key, tensor] : episode.obs) {
    if (tensor.scalar_type() != torch::kFloat32) continue;  // images are not replayed
    const torch::Tensor row = tensor[t].contiguous();
    task::ObsArray array;
    array.shape.assign(row.sizes().begin(), row.sizes().end());
    array.data.assign(row.data_ptr<float>(), row.data_ptr<float>() + row.numel());
    obs[key] = std::move(array);
  }
  return obs;
}

constexpr int kReplayErrorSteps[] = {1, 10, 50};  // the recorded rows the replay is compared at

// What the replayed episodes add up to, besides ReplayResult's counts.
struct ReplayTally {
  std::vector<int> success_modes, groups;
  std::vector<task::Path2> traces;
  std::vector<double> lags;
  std::map<std::pair<int, std::string>, std::vector<double>> errors;  // (steps, name) -> values
  std::map<std::string, std::vector<double>> info_final, info_max;
};

// The env settings stored in the dataset's env_args (else the defaults of its env type), with
// the request's overrides; `stored` says which.
envs::EnvSettings replay_env_settings(const ReplayRequest& request, const data::DatasetMeta& meta,
                                      const std::string& source, bool& stored) {
  std::vector<std::string> overrides;
  for (const auto& a : request.overrides) {
    if (!is_override(a)) throw UsageError("'" + a + "' is not a key.path=value override");
    overrides.push_back(a.rfind("env.", 0) == 0 ? a : "env." + a);
  }
  std::string text = "env:\n  type: " + meta.env + "\n";
  const nlohmann::json env_args = nlohmann::json::parse(meta.env_args, nullptr, false);
  stored = false;
  if (env_args.is_object() && env_args.contains("settings") && env_args["settings"].is_object()) {
    text = "{\"env\": " + env_args["settings"].dump() + "}";  // JSON is YAML
    stored = true;
  }
  return envs::parse_env_settings(text, source + " (env_args)", overrides);
}

// Tallies the recorded states' facts, each row's computed once: the last row's and the maxima.
void tally_recorded_info(const task::Env& e, const std::vector<task::Observation>& recorded,
                         ReplayTally& tally) {
  std::map<std::string, double> best, last;
  for (const task::Observation& o : recorded) {
    last = e.state_info(o);
    for (const auto& [name, value] : last) {
      const auto [it, first_row] = best.emplace(name, value);
      if (!first_row) it->second = std::max(it->second, value);
    }
  }
  for (const auto& [name, value] : last) {
    tally.info_final[name].push_back(value);
    tally.info_max[name].push_back(best.at(name));
  }
}

// One episode's actions replayed from its first recorded state.
struct ReplayRun {
  std::vector<task::Observation> replayed;  // the first state and the one after each action
  task::StepResult r;                       // of the last action run
  std::int64_t t = 0;                       // actions run
};

// Runs the episode's actions from its first recorded state until they run out or the episode
// ends, tallying the state errors at kReplayErrorSteps and the lags.
ReplayRun run_replay(task::Env& e, const data::Episode& episode,
                     const std::vector<task::Observation>& recorded, ReplayTally& tally) {
  const std::int64_t n = episode.length();
  ReplayRun run;
  std::optional<task::Observation> first = e.reset_to(0, recorded.front());
  if (!first) first = e.reset(0);  // envs without reset_to start from their own reset
  run.replayed.push_back(*first);
  const torch::Tensor actions = episode.actions.contiguous();
  task::StepResult& r = run.r;
  std::int64_t& t = run.t;
  for (; t < n && !r.done; ++t) {
    const float* a = actions[t].data_ptr<float>();
    r = e.step(std::vector<float>(a, a + actions.size(1)));
    run.replayed.push_back(r.obs);
    for (const int k : kReplayErrorSteps) {
      if (t + 1 != k || k >= n) continue;  // recorded row k is the state after k actions
      for (const auto& [name, value] : e.state_error(r.obs, recorded[static_cast<size_t>(k)])) {
        tally.errors[{k, name}].push_back(value);
      }
    }
    if (const auto it = r.info.find("lag"); it != r.info.end()) tally.lags.push_back(it->second);
  }
  return run;
}

// How a replay ended: success, collision, the step limit or out of actions; counted in `result`.
ReplayOutcome count_replay_outcome(const task::StepResult& r, ReplayResult& result) {
  const bool collision = r.info.count("collision") && r.info.at("collision") > 0;
  if (r.success) {
    ++result.successes;
    return ReplayOutcome::kSuccess;
  }
  if (collision) {
    ++result.collisions;
    return ReplayOutcome::kCollision;
  }
  if (r.done) {
    ++result.step_limits;
    return ReplayOutcome::kStepLimit;
  }
  ++result.actions_ran_out;
  return ReplayOutcome::kActionsRanOut;
}

// Replays episode i of `file`, counting it in `result` and `tally`.
ReplayedEpisode replay_episode(const data::DatasetFile& file, size_t i, task::Env& e,
                               const task::ModeLabeller& labeller, ReplayResult& result,
                               ReplayTally& tally) {
  const data::Episode episode = file.read_episode(i);
  const std::int64_t n = episode.length();
  std::vector<task::Observation> recorded;
  for (std::int64_t t = 0; t < n; ++t) recorded.push_back(observation_at(episode, t));
  const task::ModeLabel recorded_label = labeller.label(recorded);
  tally_recorded_info(e, recorded, tally);

  const ReplayRun run = run_replay(e, episode, recorded, tally);
  const task::StepResult& r = run.r;
  ReplayedEpisode out;
  out.label = labeller.label(run.replayed);
  out.outcome = count_replay_outcome(r, result);
  if (r.success) tally.success_modes.push_back(out.label.mode);
  result.same_mode += out.label.mode == recorded_label.mode;
  tally.traces.push_back(e.trace());
  tally.groups.push_back(r.success ? out.label.mode : -1);
  out.name = file.episode_name(i);
  const auto source_file = episode.attrs.find("source_file");
  if (source_file != episode.attrs.end()) out.source_file = source_file->second;
  out.rows = n;
  out.replayed = run.t;
  out.recorded_mode = recorded_label.mode;
  return out;
}

// Sets the result's summaries of the tallies: lags, mode diversity, state errors and facts.
void summarize_replay(const ReplayTally& tally, int num_modes, ReplayResult& result) {
  const std::vector<double>& lags = tally.lags;
  if (!lags.empty()) {
    result.lag_steps = lags.size();
    result.lag_mean = std::accumulate(lags.begin(), lags.end(), 0.0) / lags.size();
    result.lag_p95 = quantile(lags, 0.95);
  }
  result.diversity = eval::mode_diversity(tally.success_modes, num_modes);
  for (const auto& [key, values] : tally.errors) {
    result.state_errors.push_back({key.first, key.second, static_cast<int>(values.size()),
                                   quantile(values, 0.5), quantile(values, 0.9)});
  }
  for (const auto& [name, finals] : tally.info_final) {
    RecordedStateInfo info;
    info.name = name;
    info.final_median = quantile(finals, 0.5);
    const std::vector<double>& maxima = tally.info_max.at(name);
    info.max_mean = std::accumulate(maxima.begin(), maxima.end(), 0.0) / maxima.size();
    for (double m : maxima) info.max_at_least_one += m >= 1.0;
    result.recorded_info.push_back(info);
  }
}

}  // namespace

ReplayResult replay_demonstrations(const ReplayRequest& request) {
  const std::string source = request.dataset.string();
  const data::DatasetFile file = data::DatasetFile::open(request.dataset);
  const data::DatasetMeta& meta = file.meta();
  if (meta.env.empty()) throw Error(source + ": the dataset names no env (/data attr env)");
  bool stored = false;
  const envs::EnvSettings settings = replay_env_settings(request, meta, source, stored);
  auto e = envs::make_env(settings);
  auto labeller = envs::make_labeller(settings);
  if (request.on_start) request.on_start({file.num_episodes(), settings.type, stored});

  ReplayResult result;
  result.episodes = static_cast<int>(file.num_episodes());
  ReplayTally tally;
  for (size_t i = 0; i < file.num_episodes(); ++i) {
    const ReplayedEpisode out = replay_episode(file, i, *e, *labeller, result, tally);
    if (request.on_episode) request.on_episode(out);
  }
  summarize_replay(tally, labeller->num_modes(), result);
  if (request.draw_figure) result.figure = e->render_paths(tally.traces, tally.groups, 768);
  return result;
}

}  // namespace hcp::experiment
