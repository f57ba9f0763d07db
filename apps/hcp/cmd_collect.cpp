// hcp collect ENV --episodes N --seed S --out FILE.h5 [--mode M] [--figure PNG] [key=value ...]:
// scripted-expert demonstrations of an env, only the successful ones, in the dataset layout of
// hcp/data/dataset_file.h (robomimic). Overrides set env settings: "avoiding.expert.margin=0.015"
// or "env.avoiding.expert.margin=0.015".
#include <torch/torch.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <iostream>
#include <numeric>
#include <optional>
#include <random>

#include "command.h"
#include "envs/env_registry.h"
#include "hcp/core/error.h"
#include "hcp/core/progress.h"
#include "hcp/core/seeding.h"
#include "hcp/data/dataset_file.h"
#include "hcp/eval/diversity.h"
#include "hcp/eval/rollout_metrics.h"
#ifdef HCP_WITH_OPENCV
#include "hcp/env/image_io.h"
#endif

namespace fs = std::filesystem;

namespace hcp::cli {
namespace {

constexpr int kMaxAttempts = 10;  // fresh seeds per demo before giving up on it

// "avoiding.x=1" -> "env.avoiding.x=1"; "env.avoiding.x=1" stays.
std::vector<std::string> env_overrides(const std::vector<std::string>& arguments) {
  std::vector<std::string> out;
  for (const auto& a : arguments) {
    if (!is_override(a)) {
      throw UsageError("'" + a + "' is not a key.path=value override (e.g. avoiding.max_steps=300)");
    }
    out.push_back(a.rfind("env.", 0) == 0 ? a : "env." + a);
  }
  return out;
}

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

std::vector<float> clip_to(const std::vector<float>& action, const env::ArraySpec& spec) {
  std::vector<float> out = action;
  for (size_t i = 0; i < out.size() && i < spec.low.size() && i < spec.high.size(); ++i) {
    out[i] = static_cast<float>(std::clamp<double>(out[i], spec.low[i], spec.high[i]));
  }
  return out;
}

struct Rollout {
  std::vector<env::Observation> observations;  ///< before each step, and the final one
  std::vector<std::vector<float>> actions;     ///< as applied (clipped to the action spec)
  env::StepResult last;
  std::vector<double> lags;                    ///< info "lag" per step, where the env gives it
  env::Path2 trace;
};

Rollout roll_out(env::Env& e, env::Expert& expert, std::uint64_t seed, std::optional<int> mode) {
  Rollout r;
  const env::ArraySpec spec = e.action_spec();
  r.observations.push_back(e.reset(seed));
  expert.reset(seed, mode);
  do {
    r.actions.push_back(clip_to(expert.act(r.observations.back()), spec));
    r.last = e.step(r.actions.back());
    r.observations.push_back(r.last.obs);
    if (const auto it = r.last.info.find("lag"); it != r.last.info.end()) r.lags.push_back(it->second);
  } while (!r.last.done);
  r.trace = e.trace();
  return r;
}

// [n + 1] observation rows (the final one included) and [n + 1] action rows, the last 0: the
// layout of the D3IL import.
data::Episode to_episode(const Rollout& r) {
  data::Episode episode;
  const std::int64_t rows = static_cast<std::int64_t>(r.observations.size());
  for (const auto& [key, first] : r.observations.front()) {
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
  episode.actions = actions;
  return episode;
}

}  // namespace

void add_collect_command(CLI::App& root, Commands& commands) {
  struct Args {
    std::string env;
    std::vector<std::string> overrides;
    int episodes = 96;
    std::uint64_t seed = 0;
    std::string out;
    std::string mode = "balanced";
    std::string figure;
  };
  auto args = std::make_shared<Args>();
  CLI::App* app = root.add_subcommand(
      "collect", "Collect scripted-expert demonstrations of an env (successful episodes only)");
  app->add_option("ENV", args->env, "env type, e.g. avoiding")->required();
  app->add_option("overrides", args->overrides,
                  "env settings as key.path=value, e.g. avoiding.expert.margin=0.015");
  app->add_option("--episodes", args->episodes, "demonstrations to write")
      ->capture_default_str()->check(CLI::Range(1, 1000000));
  app->add_option("--seed", args->seed, "root seed: same seed, same dataset")->capture_default_str();
  app->add_option("--out", args->out, "output HDF5 file (written atomically)")->required();
  app->add_option("--mode", args->mode,
                  "balanced (each block of all modes once, shuffled), random (drawn per "
                  "episode), or a mode id")
      ->capture_default_str();
  app->add_option("--figure", args->figure, "also draw every demonstration, coloured by mode (PNG)");

  commands.push_back({app, [args] {
    const auto start = std::chrono::steady_clock::now();
    const envs::EnvSettings settings = envs::parse_env_settings(
        "env:\n  type: " + args->env + "\n", "<command line>", env_overrides(args->overrides));
    auto e = envs::make_env(settings);
    auto expert = envs::make_expert(settings);
    auto labeller = envs::make_labeller(settings);
    const int num_modes = labeller->num_modes();
    if (args->mode != "balanced" && args->mode != "random") {
      int m = -1;
      try {
        size_t used = 0;
        m = std::stoi(args->mode, &used);
        if (used != args->mode.size()) m = -1;
      } catch (const std::exception&) {
      }
      if (m < 0 || m >= num_modes) {
        throw UsageError("--mode: expected balanced, random or a mode 0.." +
                         std::to_string(num_modes - 1) + ", got '" + args->mode + "'");
      }
    }
#ifndef HCP_WITH_OPENCV
    if (!args->figure.empty()) throw UsageError("--figure needs a build with OpenCV");
#endif

    std::vector<data::Episode> episodes;
    std::vector<env::Path2> traces;
    std::vector<int> modes;
    std::vector<double> lags;
    std::vector<std::int64_t> lengths;
    int attempts = 0, collisions = 0, timeouts = 0, mismatches = 0, given_up = 0;
    ProgressReporter progress("collect", args->episodes);
    for (int i = 0; i < args->episodes; ++i) {
      const std::optional<int> mode = requested_mode(args->mode, args->seed, i, num_modes);
      bool kept = false;
      for (int a = 0; a < kMaxAttempts && !kept; ++a) {
        const std::uint64_t seed =
            derive_seed(args->seed, "collect/" + std::to_string(i) + "/" + std::to_string(a));
        Rollout r = roll_out(*e, *expert, seed, mode);
        ++attempts;
        if (!r.last.success) {
          const auto c = r.last.info.find("collision");
          if (c != r.last.info.end() && c->second > 0) ++collisions; else ++timeouts;
          continue;
        }
        const env::ModeLabel label = labeller->label(r.observations);
        if (mode && label.mode != *mode) {
          ++mismatches;
          continue;
        }
        data::Episode episode = to_episode(r);
        episode.attrs["mode"] = std::to_string(label.mode);
        episode.attrs["mode_name"] = label.name;
        episode.attrs["requested_mode"] = mode ? std::to_string(*mode) : "random";
        episode.attrs["seed"] = std::to_string(seed);
        lengths.push_back(static_cast<std::int64_t>(r.actions.size()));
        lags.insert(lags.end(), r.lags.begin(), r.lags.end());
        traces.push_back(r.trace);
        modes.push_back(label.mode);
        episodes.push_back(std::move(episode));
        kept = true;
      }
      if (!kept) ++given_up;
      progress.update(i + 1);
    }
    progress.finish();
    if (episodes.empty()) throw Error("collect: the expert succeeded in no episode; nothing written");

    nlohmann::json env_args{
        {"source", "hcp collect"},
        {"expert", "scripted (" + args->env + ")"},
        {"seed", args->seed},
        {"episodes", episodes.size()},
        {"modes", args->mode},
        {"settings", nlohmann::json::parse(envs::env_settings_json(settings))},
        {"action", "the change of the commanded position applied at each step; 0 at the last row"},
        {"rows", "observations before every step and the final one"}};
    if (args->env == "avoiding") env_args["obs"] = {{"state", {"des_x", "des_y", "c_x", "c_y"}}};
    data::DatasetMeta meta;
    meta.env = args->env;
    meta.env_args = env_args.dump();
    data::write_dataset(args->out, episodes, meta);
#ifdef HCP_WITH_OPENCV
    if (!args->figure.empty()) env::write_png(args->figure, e->render_paths(traces, modes, 768));
#endif
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();

    const eval::ModeDiversity d = eval::mode_diversity(modes, num_modes);
    const int successes = static_cast<int>(episodes.size()) + mismatches;
    std::printf("collected %zu demonstrations -> %s (%.1f s)\n", episodes.size(),
                args->out.c_str(), seconds);
    std::printf("expert success: %d of %d episodes (%.2f%%); %d collisions, %d timeouts, %d with "
                "another mode than asked%s\n",
                successes, attempts, 100.0 * successes / attempts, collisions, timeouts, mismatches,
                given_up ? (", " + std::to_string(given_up) + " demos given up").c_str() : "");
    std::printf("steps per demo: %lld..%lld, mean %.1f\n",
                static_cast<long long>(*std::min_element(lengths.begin(), lengths.end())),
                static_cast<long long>(*std::max_element(lengths.begin(), lengths.end())),
                std::accumulate(lengths.begin(), lengths.end(), 0.0) / lengths.size());
    if (!lags.empty()) {
      std::printf("lag |des - c|: mean %.4f m, p95 %.4f m\n",
                  std::accumulate(lags.begin(), lags.end(), 0.0) / lags.size(),
                  eval::quantile(lags, 0.95));
    }
    std::printf("modes: %d of %d, entropy %.3f bits (max %.3f), D3IL entropy %.3f\n",
                d.distinct_modes, num_modes, d.entropy_bits, std::log2(num_modes), d.entropy_d3il);
    std::printf("mode histogram:");
    for (int m = 0; m < num_modes; ++m) std::printf(" %d:%d", m, d.histogram[static_cast<size_t>(m)]);
    std::printf("\n");
    if (!args->figure.empty()) std::printf("figure -> %s\n", args->figure.c_str());
    return 0;
  }});
}

}  // namespace hcp::cli
