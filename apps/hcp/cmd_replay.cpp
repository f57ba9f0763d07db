// hcp replay FILE.h5 [key=value ...] [--figure PNG]: drives the dataset's env open-loop with each
// episode's actions, from the state of the episode's first observation, and reports success,
// collisions and modes per episode and in total. The env settings are those stored by
// `hcp collect` (env_args.settings), else the defaults; overrides as for collect.
#include <torch/torch.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cstdio>
#include <numeric>

#include "command.h"
#include "envs/env_registry.h"
#include "hcp/core/error.h"
#include "hcp/data/dataset_file.h"
#include "hcp/eval/diversity.h"
#include "hcp/eval/rollout_metrics.h"
#ifdef HCP_WITH_OPENCV
#include "hcp/env/image_io.h"
#endif

namespace hcp::cli {
namespace {

// Row `t` of every obs key as an env observation (float keys only).
env::Observation observation_at(const data::Episode& episode, std::int64_t t) {
  env::Observation obs;
  for (const auto& [key, tensor] : episode.obs) {
    if (tensor.scalar_type() != torch::kFloat32) continue;  // images are not replayed
    const torch::Tensor row = tensor[t].contiguous();
    env::ObsArray array;
    array.shape.assign(row.sizes().begin(), row.sizes().end());
    array.data.assign(row.data_ptr<float>(), row.data_ptr<float>() + row.numel());
    obs[key] = std::move(array);
  }
  return obs;
}

}  // namespace

void add_replay_command(CLI::App& root, Commands& commands) {
  struct Args {
    std::string file;
    std::vector<std::string> overrides;
    std::string figure;
  };
  auto args = std::make_shared<Args>();
  CLI::App* app = root.add_subcommand(
      "replay", "Replay a dataset's actions open-loop in its env: success, collisions, modes");
  app->add_option("FILE", args->file, "HDF5 dataset (hcp collect, hcp import)")->required();
  app->add_option("overrides", args->overrides, "env settings as key.path=value");
  app->add_option("--figure", args->figure, "draw the replayed paths, coloured by mode (PNG)");

  commands.push_back({app, [args] {
    const data::DatasetFile file = data::DatasetFile::open(args->file);
    const data::DatasetMeta& meta = file.meta();
    if (meta.env.empty()) throw Error(args->file + ": the dataset names no env (/data attr env)");
    std::vector<std::string> overrides;
    for (const auto& a : args->overrides) {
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
        envs::parse_env_settings(text, args->file + " (env_args)", overrides);
    auto e = envs::make_env(settings);
    auto labeller = envs::make_labeller(settings);
    std::printf("replaying %zu episodes of %s in env '%s' (%s settings)\n", file.num_episodes(),
                args->file.c_str(), settings.type.c_str(), stored ? "stored" : "default");

    int successes = 0, collisions = 0, timeouts = 0, incomplete = 0, same_mode = 0;
    std::vector<int> success_modes, groups;
    std::vector<env::Path2> traces;
    std::vector<double> lags;
    for (size_t i = 0; i < file.num_episodes(); ++i) {
      const data::Episode episode = file.read_episode(i);
      const std::int64_t n = episode.length();
      std::vector<env::Observation> recorded;
      for (std::int64_t t = 0; t < n; ++t) recorded.push_back(observation_at(episode, t));
      const env::ModeLabel recorded_label = labeller->label(recorded);

      std::optional<env::Observation> first = e->reset_to(0, recorded.front());
      if (!first) first = e->reset(0);  // envs without reset_to start from their own reset
      std::vector<env::Observation> replayed{*first};
      const torch::Tensor actions = episode.actions.contiguous();
      env::StepResult r;
      std::int64_t t = 0;
      for (; t < n && !r.done; ++t) {
        const float* a = actions[t].data_ptr<float>();
        r = e->step(std::vector<float>(a, a + actions.size(1)));
        replayed.push_back(r.obs);
        if (const auto it = r.info.find("lag"); it != r.info.end()) lags.push_back(it->second);
      }
      const bool collision = r.info.count("collision") && r.info.at("collision") > 0;
      const env::ModeLabel label = labeller->label(replayed);
      std::string outcome;
      if (r.success) {
        ++successes;
        success_modes.push_back(label.mode);
        outcome = "success";
      } else if (collision) {
        ++collisions;
        outcome = "collision at step " + std::to_string(t);
      } else if (r.done) {
        ++timeouts;
        outcome = "step limit";
      } else {
        ++incomplete;
        outcome = "actions ran out";
      }
      same_mode += label.mode == recorded_label.mode;
      traces.push_back(e->trace());
      groups.push_back(r.success ? label.mode : -1);
      const auto source = episode.attrs.find("source_file");
      std::printf("  %-8s %-16s %4lld rows, %4lld replayed: %-22s mode %2d %-18s (recorded %2d)\n",
                  file.episode_name(i).c_str(),
                  source != episode.attrs.end() ? source->second.c_str() : "",
                  static_cast<long long>(n), static_cast<long long>(t), outcome.c_str(), label.mode,
                  label.name.c_str(), recorded_label.mode);
    }
    const int total = static_cast<int>(file.num_episodes());
    std::printf("success %d of %d (%.1f%%), collisions %d, step limit %d, actions ran out %d; "
                "mode as recorded: %d of %d\n",
                successes, total, 100.0 * successes / total, collisions, timeouts, incomplete,
                same_mode, total);
    if (!lags.empty()) {
      std::printf("lag |des - c|: mean %.4f m, p95 %.4f m\n",
                  std::accumulate(lags.begin(), lags.end(), 0.0) / lags.size(),
                  eval::quantile(lags, 0.95));
    }
    const eval::ModeDiversity d = eval::mode_diversity(success_modes, labeller->num_modes());
    std::printf("modes of the successes: %d distinct, entropy %.3f bits, D3IL entropy %.3f\n",
                d.distinct_modes, d.entropy_bits, d.entropy_d3il);
#ifdef HCP_WITH_OPENCV
    if (!args->figure.empty()) {
      env::write_png(args->figure, e->render_paths(traces, groups, 768));
      std::printf("figure -> %s\n", args->figure.c_str());
    }
#else
    if (!args->figure.empty()) throw UsageError("--figure needs a build with OpenCV");
#endif
    return 0;
  }});
}

}  // namespace hcp::cli
