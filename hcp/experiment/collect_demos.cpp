#include "hcp/experiment/collect_demos.h"

#include <torch/torch.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <numeric>
#include <optional>
#include <random>
#include <sstream>

#include "envs/env_registry.h"
#include "hcp/core/error.h"
#include "hcp/core/progress.h"
#include "hcp/core/quantile.h"
#include "hcp/core/seeding.h"
#include "hcp/data/dataset_file.h"
#ifdef HCP_WITH_OPENCV
#include "hcp/task/image_io.h"
#endif

namespace hcp::experiment {
namespace {

constexpr int kMaxAttempts = 10;  // fresh seeds per demo before giving up on it

// The mode asked of demo i: a fixed mode, none (the expert draws it), or balanced: every block of
// num_modes consecutive demos is a seeded permutation of all modes (96 demos = 4 per mode, as in
// D3IL's data set).
std::optional<int> requested_mode(const std::string& policy, std::uint64_t seed, int index,
                                  int num_modes) {
  if (policy == "random") return std::nullopt;
  if (policy != "balanced") return std::stoi(policy);
  const int block = index / num_modes;
  std::vector<int> order(static_cast<size_t>(num_modes));
  std::iota(order.begin(), order.end(), 0);
  std::mt19937_64 rng = make_rng(seed, "collect/modes/" + std::to_string(block));
  for (int k = num_modes - 1; k > 0; --k) {  // Fisher-Yates with portable integer draws
    std::swap(order[static_cast<size_t>(k)], order[static_cast<size_t>(rng() % (k + 1))]);
  }
  return order[static_cast<size_t>(index % num_modes)];
}

std::vector<float> clip_to(const std::vector<float>& action, const task::ArraySpec& spec) {
  std::vector<float> out = action;
  for (size_t i = 0; i < out.size() && i < spec.low.size() && i < spec.high.size(); ++i) {
    out[i] = static_cast<float>(std::clamp<double>(out[i], spec.low[i], spec.high[i]));
  }
  return out;
}

struct Rollout {
  std::vector<task::Observation> observations;  ///< before each step, and the final one
  std::vector<std::vector<float>> actions;     ///< as applied (clipped to the action spec)
  task::StepResult last;
  std::vector<double> lags;                    ///< info "lag" per step, where the env gives it
  task::Path2 trace;
  std::vector<float> idle;                     ///< the env's idle action in the final state
};

Rollout roll_out(task::Env& e, task::Expert& expert, std::uint64_t seed, std::optional<int> mode) {
  Rollout r;
  const task::ArraySpec spec = e.action_spec();
  r.observations.push_back(e.reset(seed));
  expert.reset(seed, mode);
  do {
    r.actions.push_back(clip_to(expert.act(r.observations.back()), spec));
    r.last = e.step(r.actions.back());
    r.observations.push_back(r.last.obs);
    if (const auto it = r.last.info.find("lag"); it != r.last.info.end()) r.lags.push_back(it->second);
  } while (!r.last.done);
  r.trace = e.trace();
  r.idle = e.idle_action(r.observations.back());
  return r;
}

// The images of `key` as the dataset stores them: [n, H, W, C] uint8, from the env's [C, H, W]
// floats in [0, 1] (rendered as bytes / 255, so the round trip is exact).
torch::Tensor image_rows(const std::vector<task::Observation>& observations, const std::string& key,
                         const std::vector<std::int64_t>& chw) {
  const std::int64_t c = chw[0], h = chw[1], w = chw[2];
  const std::int64_t rows = static_cast<std::int64_t>(observations.size());
  torch::Tensor t = torch::empty({rows, h, w, c}, torch::kUInt8);
  std::uint8_t* out = t.data_ptr<std::uint8_t>();
  for (const auto& obs : observations) {
    const std::vector<float>& v = obs.at(key).data;
    for (std::int64_t y = 0; y < h; ++y) {
      for (std::int64_t x = 0; x < w; ++x) {
        for (std::int64_t ch = 0; ch < c; ++ch) {
          const float value = v[static_cast<size_t>((ch * h + y) * w + x)];
          *out++ = static_cast<std::uint8_t>(std::lround(std::clamp(value, 0.0f, 1.0f) * 255.0f));
        }
      }
    }
  }
  return t;
}

// [n + 1] observation rows (the final one included) and [n + 1] action rows, the last the env's
// idle action (0 for Avoiding: the layout of the D3IL import).
data::Episode to_episode(const Rollout& r) {
  data::Episode episode;
  const std::int64_t rows = static_cast<std::int64_t>(r.observations.size());
  for (const auto& [key, first] : r.observations.front()) {
    if (first.shape.size() == 3) {  // an image [C, H, W] in [0, 1] -> stored [n, H, W, C] uint8
      episode.obs[key] = image_rows(r.observations, key, first.shape);
      continue;
    }
    std::vector<std::int64_t> shape{rows};
    shape.insert(shape.end(), first.shape.begin(), first.shape.end());
    torch::Tensor t = torch::empty(shape, torch::kFloat32);
    float* out = t.data_ptr<float>();
    for (const auto& obs : r.observations) {
      const auto& values = obs.at(key).data;
      out = std::copy(values.begin(), values.end(), out);
    }
    episode.obs[key] = t;
  }
  const std::int64_t dim = static_cast<std::int64_t>(r.actions.front().size());
  torch::Tensor actions = torch::zeros({rows, dim}, torch::kFloat32);
  float* out = actions.data_ptr<float>();
  for (const auto& a : r.actions) out = std::copy(a.begin(), a.end(), out);
  std::copy(r.idle.begin(), r.idle.end(), out);
  episode.actions = actions;
  return episode;
}

void check_mode_policy(const std::string& policy, int num_modes) {
  if (policy == "balanced" || policy == "random") return;
  int m = -1;
  try {
    size_t used = 0;
    m = std::stoi(policy, &used);
    if (used != policy.size()) m = -1;
  } catch (const std::exception&) {
  }
  if (m < 0 || m >= num_modes) {
    throw UsageError("collect mode: expected balanced, random or a mode 0.." +
                     std::to_string(num_modes - 1) + ", got '" + policy + "'");
  }
}

// The kept demonstrations, with what the summary and the figure need of them.
struct CollectedDemos {
  std::vector<data::Episode> episodes;
  std::vector<task::Path2> traces;
  std::vector<int> modes;
  std::vector<double> lags;
  std::vector<std::int64_t> lengths;
};

// Rolls out demo i (in `mode` when one is asked) with up to kMaxAttempts fresh seeds, keeping
// the first success in the mode asked; counts the attempts in `summary`. Whether one was kept.
bool collect_demo(task::Env& e, task::Expert& expert, const task::ModeLabeller& labeller,
                  const CollectSettings& c, int i, std::optional<int> mode, CollectSummary& summary,
                  CollectedDemos& demos) {
  for (int a = 0; a < kMaxAttempts; ++a) {
    const std::uint64_t seed =
        derive_seed(c.seed, "collect/" + std::to_string(i) + "/" + std::to_string(a));
    Rollout r = roll_out(e, expert, seed, mode);
    ++summary.attempts;
    if (!r.last.success) {
      const auto hit = r.last.info.find("collision");
      if (hit != r.last.info.end() && hit->second > 0) {
        ++summary.collisions;
      } else {
        ++summary.timeouts;
      }
      continue;
    }
    const task::ModeLabel label = labeller.label(r.observations);
    if (mode && label.mode != *mode) {
      ++summary.mismatches;
      continue;
    }
    data::Episode episode = to_episode(r);
    episode.attrs["mode"] = std::to_string(label.mode);
    episode.attrs["mode_name"] = label.name;
    episode.attrs["requested_mode"] = mode ? std::to_string(*mode) : "random";
    episode.attrs["seed"] = std::to_string(seed);
    demos.lengths.push_back(static_cast<std::int64_t>(r.actions.size()));
    demos.lags.insert(demos.lags.end(), r.lags.begin(), r.lags.end());
    demos.traces.push_back(r.trace);
    demos.modes.push_back(label.mode);
    demos.episodes.push_back(std::move(episode));
    return true;
  }
  return false;
}

// The dataset's env_args: where the demonstrations came from and what their arrays mean.
nlohmann::json collect_env_args(const envs::EnvSettings& settings, const CollectSettings& c,
                                const task::Env& e, std::size_t episodes) {
  nlohmann::json env_args{{"source", "hcp collect"},
                          {"expert", "scripted (" + settings.type + ")"},
                          {"seed", c.seed},
                          {"episodes", episodes},
                          {"modes", c.mode},
                          {"settings", nlohmann::json::parse(envs::env_settings_json(settings))},
                          {"rows", "observations before every step and the final one"}};
  // What the arrays mean, in the env's own words (hcp/task/env.h).
  if (const std::string action = e.describe_action(); !action.empty()) {
    env_args["action"] = action;
  }
  const std::map<std::string, task::ObsDescription> described = e.describe_observations();
  if (!described.empty()) {
    nlohmann::json obs = nlohmann::json::object();
    for (const auto& [key, d] : described) {
      if (d.elements.empty()) {
        obs[key] = d.text;
      } else {
        obs[key] = d.elements;
      }
    }
    env_args["obs"] = obs;
  }
  return env_args;
}

// Sets the summary's counts and statistics of the kept demonstrations (all but the time).
void summarize_collection(const CollectedDemos& demos, int num_modes, CollectSummary& summary) {
  const std::vector<std::int64_t>& lengths = demos.lengths;
  const std::vector<double>& lags = demos.lags;
  summary.kept = static_cast<int>(demos.episodes.size());
  summary.successes = summary.kept + summary.mismatches;
  summary.min_steps = *std::min_element(lengths.begin(), lengths.end());
  summary.max_steps = *std::max_element(lengths.begin(), lengths.end());
  summary.mean_steps = std::accumulate(lengths.begin(), lengths.end(), 0.0) / lengths.size();
  if (!lags.empty()) {
    summary.lag_mean = std::accumulate(lags.begin(), lags.end(), 0.0) / lags.size();
    summary.lag_p95 = quantile(lags, 0.95);
  }
  summary.diversity = eval::mode_diversity(demos.modes, num_modes);
}

}  // namespace

CollectSummary collect_demonstrations(const CollectRequest& request) {
  const auto start = std::chrono::steady_clock::now();
  const envs::EnvSettings& settings = request.env;
  const CollectSettings& c = request.collect;
  auto e = envs::make_env(settings);
  auto expert = envs::make_expert(settings);
  auto labeller = envs::make_labeller(settings);
  const int num_modes = labeller->num_modes();
  check_mode_policy(c.mode, num_modes);
#ifndef HCP_WITH_OPENCV
  if (!request.figure.empty()) throw UsageError("a collection figure needs a build with OpenCV");
#endif

  CollectSummary summary;
  summary.num_modes = num_modes;
  CollectedDemos demos;
  ProgressReporter progress("collect", c.episodes);
  for (int i = 0; i < c.episodes; ++i) {
    const std::optional<int> mode = requested_mode(c.mode, c.seed, i, num_modes);
    if (!collect_demo(*e, *expert, *labeller, c, i, mode, summary, demos)) ++summary.given_up;
    progress.update(i + 1);
  }
  progress.finish();
  if (demos.episodes.empty()) {
    throw Error("collect: the expert succeeded in no episode; nothing written");
  }

  data::DatasetMeta meta;
  meta.env = settings.type;
  meta.env_args = collect_env_args(settings, c, *e, demos.episodes.size()).dump();
  data::write_dataset(request.out, demos.episodes, meta);
#ifdef HCP_WITH_OPENCV
  if (!request.figure.empty()) {
    const task::Image figure = e->render_paths(demos.traces, demos.modes, 768);
    if (figure.empty()) {
      spdlog::info("{}: not drawn (env {} has no renderer)", request.figure.string(),
                   settings.type);
    } else {
      task::write_png(request.figure, figure);
    }
  }
#endif

  summarize_collection(demos, num_modes, summary);
  summary.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return summary;
}

std::string format_collect_summary(const CollectSummary& s) {
  char line[512];
  std::ostringstream out;
  std::snprintf(line, sizeof line,
                "expert success: %d of %d episodes (%.2f%%); %d collisions, %d timeouts, %d with "
                "another mode than asked",
                s.successes, s.attempts, 100.0 * s.successes / std::max(1, s.attempts),
                s.collisions, s.timeouts, s.mismatches);
  out << line;
  if (s.given_up) out << ", " << s.given_up << " demos given up";
  out << "\n";
  std::snprintf(line, sizeof line, "steps per demo: %lld..%lld, mean %.1f\n",
                static_cast<long long>(s.min_steps), static_cast<long long>(s.max_steps),
                s.mean_steps);
  out << line;
  if (s.lag_mean >= 0) {
    std::snprintf(line, sizeof line, "lag |des - c|: mean %.4f m, p95 %.4f m\n", s.lag_mean,
                  s.lag_p95);
    out << line;
  }
  const eval::ModeDiversity& d = s.diversity;
  std::snprintf(line, sizeof line, "modes: %d of %d, entropy %.3f bits (max %.3f), D3IL entropy %.3f\n",
                d.distinct_modes, s.num_modes, d.entropy_bits, std::log2(s.num_modes),
                d.entropy_d3il);
  out << line << "mode histogram:";
  for (int m = 0; m < s.num_modes; ++m) out << " " << m << ":" << d.histogram[static_cast<size_t>(m)];
  out << "\n";
  return out.str();
}

}  // namespace hcp::experiment
