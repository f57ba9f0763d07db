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

}  // namespace

ReplayResult replay_demonstrations(const ReplayRequest& request) {
  const std::string source = request.dataset.string();
  const data::DatasetFile file = data::DatasetFile::open(request.dataset);
  const data::DatasetMeta& meta = file.meta();
  if (meta.env.empty()) throw Error(source + ": the dataset names no env (/data attr env)");
  std::vector<std::string> overrides;
  for (const auto& a : request.overrides) {
    if (!is_override(a)) throw UsageError("'" + a + "' is not a key.path=value override");
    overrides.push_back(a.rfind("env.", 0) == 0 ? a : "env." + a);
  }
  std::string text = "env:\n  type: " + meta.env + "\n";
  const nlohmann::json env_args = nlohmann::json::parse(meta.env_args, nullptr, false);
  bool stored = false;
  if (env_args.is_object() && env_args.contains("settings") && env_args["settings"].is_object()) {
    text = "{\"env\": " + env_args["settings"].dump() + "}";  // JSON is YAML
    stored = true;
  }
  const envs::EnvSettings settings =
      envs::parse_env_settings(text, source + " (env_args)", overrides);
  auto e = envs::make_env(settings);
  auto labeller = envs::make_labeller(settings);
  if (request.on_start) request.on_start({file.num_episodes(), settings.type, stored});

  ReplayResult result;
  result.episodes = static_cast<int>(file.num_episodes());
  std::vector<int> success_modes, groups;
  std::vector<task::Path2> traces;
  std::vector<double> lags;
  constexpr int kErrorSteps[] = {1, 10, 50};
  std::map<std::pair<int, std::string>, std::vector<double>> errors;  // (steps, name) -> values
  std::map<std::string, std::vector<double>> info_final, info_max;
  for (size_t i = 0; i < file.num_episodes(); ++i) {
    const data::Episode episode = file.read_episode(i);
    const std::int64_t n = episode.length();
    std::vector<task::Observation> recorded;
    for (std::int64_t t = 0; t < n; ++t) recorded.push_back(observation_at(episode, t));
    const task::ModeLabel recorded_label = labeller->label(recorded);
    // The recorded states' facts, each row's computed once: the last row's and the maxima.
    std::map<std::string, double> best, last;
    for (const task::Observation& o : recorded) {
      last = e->state_info(o);
      for (const auto& [name, value] : last) {
        const auto [it, first_row] = best.emplace(name, value);
        if (!first_row) it->second = std::max(it->second, value);
      }
    }
    for (const auto& [name, value] : last) {
      info_final[name].push_back(value);
      info_max[name].push_back(best.at(name));
    }

    std::optional<task::Observation> first = e->reset_to(0, recorded.front());
    if (!first) first = e->reset(0);  // envs without reset_to start from their own reset
    std::vector<task::Observation> replayed{*first};
    const torch::Tensor actions = episode.actions.contiguous();
    task::StepResult r;
    std::int64_t t = 0;
    for (; t < n && !r.done; ++t) {
      const float* a = actions[t].data_ptr<float>();
      r = e->step(std::vector<float>(a, a + actions.size(1)));
      replayed.push_back(r.obs);
      for (const int k : kErrorSteps) {
        if (t + 1 != k || k >= n) continue;  // recorded row k is the state after k actions
        for (const auto& [name, value] : e->state_error(r.obs, recorded[static_cast<size_t>(k)])) {
          errors[{k, name}].push_back(value);
        }
      }
      if (const auto it = r.info.find("lag"); it != r.info.end()) lags.push_back(it->second);
    }
    const bool collision = r.info.count("collision") && r.info.at("collision") > 0;
    ReplayedEpisode out;
    out.label = labeller->label(replayed);
    if (r.success) {
      ++result.successes;
      success_modes.push_back(out.label.mode);
      out.outcome = ReplayOutcome::kSuccess;
    } else if (collision) {
      ++result.collisions;
      out.outcome = ReplayOutcome::kCollision;
    } else if (r.done) {
      ++result.step_limits;
      out.outcome = ReplayOutcome::kStepLimit;
    } else {
      ++result.actions_ran_out;
      out.outcome = ReplayOutcome::kActionsRanOut;
    }
    result.same_mode += out.label.mode == recorded_label.mode;
    traces.push_back(e->trace());
    groups.push_back(r.success ? out.label.mode : -1);
    out.name = file.episode_name(i);
    const auto source_file = episode.attrs.find("source_file");
    if (source_file != episode.attrs.end()) out.source_file = source_file->second;
    out.rows = n;
    out.replayed = t;
    out.recorded_mode = recorded_label.mode;
    if (request.on_episode) request.on_episode(out);
  }
  if (!lags.empty()) {
    result.lag_steps = lags.size();
    result.lag_mean = std::accumulate(lags.begin(), lags.end(), 0.0) / lags.size();
    result.lag_p95 = quantile(lags, 0.95);
  }
  result.diversity = eval::mode_diversity(success_modes, labeller->num_modes());
  for (const auto& [key, values] : errors) {
    result.state_errors.push_back({key.first, key.second, static_cast<int>(values.size()),
                                   quantile(values, 0.5), quantile(values, 0.9)});
  }
  for (const auto& [name, finals] : info_final) {
    RecordedStateInfo info;
    info.name = name;
    info.final_median = quantile(finals, 0.5);
    const std::vector<double>& maxima = info_max[name];
    info.max_mean = std::accumulate(maxima.begin(), maxima.end(), 0.0) / maxima.size();
    for (double m : maxima) info.max_at_least_one += m >= 1.0;
    result.recorded_info.push_back(info);
  }
  if (request.draw_figure) result.figure = e->render_paths(traces, groups, 768);
  return result;
}

}  // namespace hcp::experiment
