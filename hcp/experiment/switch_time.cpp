#include "hcp/experiment/switch_time.h"

#include <spdlog/spdlog.h>
#include <torch/torch.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <mutex>
#include <sstream>

#include "envs/env_registry.h"
#include "hcp/core/atomic_file.h"
#include "hcp/core/error.h"
#include "hcp/core/progress.h"
#include "hcp/core/runtime.h"
#include "hcp/core/seeding.h"
#include "hcp/core/settings_json.h"
#include "hcp/policy/obs_preprocess.h"
#include "hcp/policy/policy_loader.h"
#include "hcp/switching/chain_features.h"
#include "hcp/switching/selection_seeds.h"
#ifdef HCP_WITH_HDF5
#include "hcp/data/dataset_file.h"
#endif
#ifdef HCP_WITH_OPENCV
#include "hcp/eval/line_plot.h"
#include "hcp/task/image_io.h"
#endif

namespace hcp::experiment {
namespace {

namespace fs = std::filesystem;

// The first To observation rows of evenly spaced episodes of the dataset, [M, To, ...] in the
// Policy contract. An episode shorter than To repeats its last row.
policy::ObsBatch dataset_observations(const ExperimentSettings& s, const policy::PolicyShape& shape,
                                      std::int64_t to) {
#ifdef HCP_WITH_HDF5
  if (s.dataset.path.empty()) {
    throw ConfigError("switch.source: dataset needs dataset.path (or use switch.source: env)");
  }
  const data::DatasetFile file = data::DatasetFile::open(s.dataset.path);
  const std::int64_t episodes = static_cast<std::int64_t>(file.num_episodes());
  const std::int64_t m = std::min<std::int64_t>(s.switch_time.observations, episodes);
  std::map<std::string, std::vector<torch::Tensor>> rows;
  for (std::int64_t i = 0; i < m; ++i) {
    const std::int64_t index = m == 1 ? 0 : i * (episodes - 1) / (m - 1);
    const data::Episode e = file.read_episode(static_cast<size_t>(index));
    for (const models::ObsKeySpec& key : shape.obs) {
      const auto it = e.obs.find(key.name);
      if (it == e.obs.end()) {
        throw Error(s.dataset.path + ": has no observation '" + key.name + "' (the teacher's key)");
      }
      const std::int64_t n = it->second.size(0);
      const torch::Tensor idx = torch::clamp(torch::arange(to), 0, n - 1);
      rows[key.name].push_back(it->second.index_select(0, idx));
    }
  }
  policy::ObsBatch stored;
  for (auto& [key, list] : rows) stored[key] = torch::stack(list);
  return policy::to_policy_obs(stored, shape);
#else
  (void)s;
  (void)shape;
  (void)to;
  throw ConfigError("switch.source: dataset needs a build with HDF5 (HCP_WITH_HDF5=ON)");
#endif
}

// The first observation of M env resets, repeated over To steps (as a rollout's history starts).
policy::ObsBatch env_observations(const ExperimentSettings& s, const policy::PolicyShape& shape,
                                  std::int64_t to) {
  auto e = envs::make_env(s.env);
  std::map<std::string, std::vector<torch::Tensor>> rows;
  for (int i = 0; i < s.switch_time.observations; ++i) {
    const task::Observation obs =
        e->reset(derive_seed(s.switch_time.seed, "switch.obs." + std::to_string(i)));
    for (const models::ObsKeySpec& key : shape.obs) {
      const auto it = obs.find(key.name);
      if (it == obs.end()) {
        throw Error("env '" + s.env.type + "' gives no observation '" + key.name +
                    "' (the teacher's key)");
      }
      const task::ObsArray& a = it->second;
      const torch::Tensor one =
          torch::from_blob(const_cast<float*>(a.data.data()), a.shape, torch::kFloat32).clone();
      std::vector<torch::Tensor> steps(static_cast<size_t>(to), one);
      rows[key.name].push_back(torch::stack(steps));
    }
  }
  policy::ObsBatch out;
  for (auto& [key, list] : rows) out[key] = torch::stack(list);
  return out;
}

// The curves of every observation averaged entry by entry; K(t) is the most common value (the
// smaller one on a tie).
switching::SwitchCurves average_curves(const std::vector<switching::SwitchCurves>& all) {
  switching::SwitchCurves out = all.front();
  const size_t n = out.t.size();
  const double m = static_cast<double>(all.size());
  for (size_t i = 0; i < n; ++i) {
    double gap = 0, smoothed = 0, change = 0;
    std::map<int, int> votes;
    for (const auto& c : all) {
      gap += c.gap[i];
      smoothed += c.gap_smoothed[i];
      change += c.change[i];
      ++votes[c.k[i]];
    }
    out.gap[i] = gap / m;
    out.gap_smoothed[i] = smoothed / m;
    out.change[i] = change / m;
    int best = out.k[i], count = -1;
    for (const auto& [k, v] : votes) {
      if (v > count) {
        best = k;
        count = v;
      }
    }
    out.k[i] = best;
  }
  return out;
}

// The N_s of every seed, in seed order; an outcome with no seeds counts as its one result.
std::vector<std::int64_t> seed_prefixes(const SwitchTimeOutcome& o) {
  std::vector<std::int64_t> out;
  for (const SwitchSeedResult& r : o.per_seed) out.push_back(r.prefix_steps);
  if (out.empty()) out.push_back(o.prefix_steps);
  return out;
}

std::string curves_csv(const switching::SwitchCurves& c) {
  std::ostringstream out;
  out.precision(10);
  out << "step,t,noise_share,k,gap,gap_smoothed,change\n";
  for (size_t i = 0; i < c.t.size(); ++i) {
    out << i << "," << c.t[i] << "," << c.noise_share[i] << "," << c.k[i] << "," << c.gap[i] << ","
        << c.gap_smoothed[i] << "," << c.change[i] << "\n";
  }
  return out.str();
}

#ifdef HCP_WITH_OPENCV
// The paper's Fig. "areas": (a) modality formation (K and the smoothed gap), (b) contraction
// speed c(t) and the noise share, over the SDE steps in sampling order, t_s* marked.
task::Image phases_figure(const SwitchTimeOutcome& o, double tau) {
  const switching::SwitchCurves& c = o.curves;
  std::vector<double> steps(c.t.size());
  for (size_t i = 0; i < steps.size(); ++i) steps[i] = static_cast<double>(i);
  std::vector<double> k(c.k.begin(), c.k.end());
  const auto marker = [&](const std::vector<double>& values, int axis) {
    const auto [lo, hi] = std::minmax_element(values.begin(), values.end());
    const double x = static_cast<double>(o.prefix_steps);
    const std::string label =
        o.found ? "t_s* (" + format_switch_range(o) + ")" : "fallback " + format_switch_range(o);
    return eval::PlotSeries{label, {x, x}, {*lo, *hi}, axis, false};
  };
  const auto per_step = [](const char* title, const char* y_label, const char* y2_label) {
    eval::LinePlot plot;
    plot.title = title;
    plot.x_label = "SDE step (sampling order)";
    plot.y_label = y_label;
    plot.y2_label = y2_label;
    return plot;
  };
  eval::LinePlot a = per_step("(a) modality formation", "inter-mode gap (smoothed)", "K(t) by BIC");
  a.series.push_back({"gap_s(t)", steps, c.gap_smoothed, 0, false});
  a.series.push_back({"tau", {0.0, steps.back()}, {tau, tau}, 0, false});
  a.series.push_back({"K(t)", steps, k, 1, false});
  a.series.push_back(marker(c.gap_smoothed, 0));
  eval::LinePlot b =
      per_step("(b) contraction speed and noise share", "c(t)", "1 - alphas_cumprod(t)");
  b.series.push_back({"c(t)", steps, c.change, 0, false});
  b.series.push_back({"noise share", steps, c.noise_share, 1, false});
  b.series.push_back(marker(c.change, 0));
  return eval::hstack({eval::render_line_plot(a), eval::render_line_plot(b)});
}
#endif

// One seed's selection: its observations' curves averaged, the rule applied, and its N_s and
// t_s* (the fallback prefix where no step meets the rule).
struct SwitchSeedSelection {
  SwitchSeedResult result;
  std::string reason;
  switching::SwitchCurves curves;
};

// The selection of the seed `seed` from the curves of each of its observations.
SwitchSeedSelection select_switch_seed(const std::vector<switching::SwitchCurves>& per_observation,
                                       const switching::SwitchTimeSettings& st, std::uint64_t seed,
                                       std::int64_t chain_steps) {
  switching::SwitchCurves curves = average_curves(per_observation);
  const switching::SwitchDecision d =
      switching::apply_switch_rule(curves, {st.tau, st.eta, st.gamma, st.window});
  SwitchSeedResult r;
  r.seed = seed;
  r.found = d.found;
  if (d.found) {
    r.prefix_steps = static_cast<std::int64_t>(d.index);
    r.t_switch = d.t;
  } else {
    r.prefix_steps = std::min<std::int64_t>(st.fallback_prefix, chain_steps);
    r.t_switch = r.prefix_steps < static_cast<std::int64_t>(curves.t.size())
                     ? curves.t[static_cast<size_t>(r.prefix_steps)]
                     : -1;
  }
  return {r, d.reason, std::move(curves)};
}

// Writes switch_time.json (with the settings), the median seed's curves.csv, with several seeds
// every seed's curves_seed<i>.csv, and (with OpenCV) phases.png into `out_dir`, created.
void write_switch_time_files(const fs::path& out_dir, const SwitchTimeOutcome& o,
                             const std::vector<switching::SwitchCurves>& curves_per_seed,
                             const switching::SwitchTimeSettings& st) {
  fs::create_directories(out_dir);
  nlohmann::json json = switch_time_to_json(o);
  json["settings"] = settings_to_json(st);
  write_file_atomic(out_dir / "curves.csv", curves_csv(o.curves));
  if (curves_per_seed.size() > 1) {
    for (size_t i = 0; i < curves_per_seed.size(); ++i) {
      write_file_atomic(out_dir / ("curves_seed" + std::to_string(i) + ".csv"),
                        curves_csv(curves_per_seed[i]));
    }
  }
#ifdef HCP_WITH_OPENCV
  task::write_png(out_dir / "phases.png", phases_figure(o, st.tau));
#endif
  write_file_atomic(out_dir / "switch_time.json", json.dump(2) + "\n");
}

}  // namespace

struct SwitchTimeSelection::Impl {
  ExperimentSettings settings;
  policy::LoadedModels loaded;
  policy::ObsBatch observations;
  std::int64_t chain_steps = 0;

  // The curves of every (seed, observation) pair, seed after seed, each pair counted on
  // `progress` as it finishes.
  std::vector<switching::SwitchCurves> pair_curves(ProgressReporter& progress) const;
};

std::vector<switching::SwitchCurves> SwitchTimeSelection::Impl::pair_curves(
    ProgressReporter& progress) const {
  const switching::SwitchTimeSettings& st = settings.switch_time;
  const std::int64_t n_obs = observations.begin()->second.size(0);
  // Every (seed, observation) pair is its own chain, computed side by side on runtime.threads
  // threads (one intra-op thread each); each pair's result does not depend on the thread count.
  const std::size_t pairs = static_cast<std::size_t>(st.seeds * n_obs);
  std::vector<switching::SwitchCurves> out(pairs);
  std::mutex progress_mutex;
  std::int64_t pairs_done = 0;
  const int threads = loaded.models.device.is_cpu() ? worker_threads() : 1;
  run_side_by_side(pairs, threads, [&](std::size_t i) {
    const std::int64_t s = static_cast<std::int64_t>(i) / n_obs;
    const std::int64_t b = static_cast<std::int64_t>(i) % n_obs;
    policy::ObsBatch one;
    for (const auto& [key, value] : observations) one[key] = value.narrow(0, b, 1);
    switching::SwitchTimeSettings per = st;
    per.seed = derive_seed(switching::selection_seed(st.seed, static_cast<int>(s)),
                           "switch.chains." + std::to_string(b));
    const switching::ChainFeatures f =
        switching::teacher_chain_features(loaded.models, loaded.normalizer, one, chain_steps, per);
    const std::vector<int> t(f.timesteps.begin(), f.timesteps.end());
    out[i] = switching::switch_curves(f.features.front(), t, f.alphas_cumprod, st.k_max, st.window,
                                      st.grid_points);
    std::lock_guard<std::mutex> lock(progress_mutex);
    progress.update(++pairs_done);
  });
  return out;
}

SwitchTimeSelection::SwitchTimeSelection(const ExperimentSettings& settings,
                                         const fs::path& teacher, c10::Device device)
    : impl_(std::make_unique<Impl>()) {
  impl_->settings = settings;
  impl_->loaded = policy::load_models({teacher, {}}, device);
  const policy::SamplerModels& m = impl_->loaded.models;
  impl_->chain_steps = policy::resolved_inference_steps(settings.sampler, m.policy.noise_scheduler);
  const std::int64_t to = m.policy.n_obs_steps;
  const policy::PolicyShape& shape = m.teacher->shape();
  impl_->observations = settings.switch_time.source == "env"
                            ? env_observations(settings, shape, to)
                            : dataset_observations(settings, shape, to);
  const std::int64_t flat = m.policy.horizon * shape.action_dim;
  if (settings.switch_time.feature == "element" && settings.switch_time.element >= flat) {
    throw ConfigError("switch.element: " + std::to_string(settings.switch_time.element) +
                      " is outside the flattened action chunk (" + std::to_string(flat) +
                      " elements)");
  }
}

SwitchTimeSelection::~SwitchTimeSelection() = default;

SwitchTimeOutcome SwitchTimeSelection::run(const fs::path& out_dir) {
  const auto start = std::chrono::steady_clock::now();
  const switching::SwitchTimeSettings& st = impl_->settings.switch_time;
  const std::int64_t observations = impl_->observations.begin()->second.size(0);

  SwitchTimeOutcome o;
  o.chain_steps = impl_->chain_steps;
  o.observations = static_cast<int>(observations);
  o.samples = st.samples;
  // The whole selection once per seed: the same observations, other chain noise. Seed 0 draws
  // exactly the chains of a single selection (selection_seed(seed, 0) = seed).
  std::vector<switching::SwitchCurves> curves_per_seed;
  std::vector<std::string> reasons;
  std::vector<std::int64_t> prefixes;
  ProgressReporter progress("switch-time", st.seeds * observations);
  const std::vector<switching::SwitchCurves> pair_curves = impl_->pair_curves(progress);
  for (int s = 0; s < st.seeds; ++s) {
    const std::uint64_t seed = switching::selection_seed(st.seed, s);
    std::vector<switching::SwitchCurves> per_observation(
        pair_curves.begin() + s * observations, pair_curves.begin() + (s + 1) * observations);
    SwitchSeedSelection selection =
        select_switch_seed(per_observation, st, seed, impl_->chain_steps);
    o.per_seed.push_back(selection.result);
    prefixes.push_back(selection.result.prefix_steps);
    reasons.push_back(selection.reason);
    curves_per_seed.push_back(std::move(selection.curves));
  }
  progress.finish();

  // Every seed's chain has the same grid of timesteps, so the median seed's t_s* is the timestep
  // of the median N_s.
  const switching::PrefixSpread spread = switching::prefix_spread(prefixes);
  const size_t m = spread.median_index;
  o.median_seed = static_cast<int>(m);
  o.found = o.per_seed[m].found;
  o.t_switch = o.per_seed[m].t_switch;
  o.prefix_steps = o.per_seed[m].prefix_steps;
  o.reason = reasons[m];
  o.curves = curves_per_seed[m];
  o.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();

  write_switch_time_files(out_dir, o, curves_per_seed, st);
  return o;
}

nlohmann::json switch_time_to_json(const SwitchTimeOutcome& o) {
  nlohmann::json per_seed = nlohmann::json::array();
  for (const SwitchSeedResult& r : o.per_seed) {
    per_seed.push_back({{"seed", r.seed},
                        {"found", r.found},
                        {"t_switch", r.t_switch},
                        {"prefix_steps", r.prefix_steps}});
  }
  const switching::PrefixSpread spread = switching::prefix_spread(seed_prefixes(o));
  return {
      {"found", o.found},         {"t_switch", o.t_switch},       {"prefix_steps", o.prefix_steps},
      {"reason", o.reason},       {"chain_steps", o.chain_steps}, {"observations", o.observations},
      {"samples", o.samples},     {"per_seed", per_seed},         {"median_seed", o.median_seed},
      {"prefix_min", spread.min}, {"prefix_max", spread.max},     {"seconds", o.seconds}};
}

SwitchTimeOutcome switch_time_from_json(const nlohmann::json& j) {
  SwitchTimeOutcome o;
  o.found = j.at("found").get<bool>();
  o.t_switch = j.at("t_switch").get<std::int64_t>();
  o.prefix_steps = j.at("prefix_steps").get<std::int64_t>();
  o.reason = j.at("reason").get<std::string>();
  o.chain_steps = j.at("chain_steps").get<std::int64_t>();
  o.observations = j.at("observations").get<int>();
  o.samples = j.at("samples").get<int>();
  o.seconds = j.at("seconds").get<double>();
  if (j.contains("per_seed")) {
    for (const nlohmann::json& r : j.at("per_seed")) {
      o.per_seed.push_back({r.at("seed").get<std::uint64_t>(), r.at("found").get<bool>(),
                            r.at("t_switch").get<std::int64_t>(),
                            r.at("prefix_steps").get<std::int64_t>()});
    }
    o.median_seed = j.value("median_seed", 0);
  }
  if (o.per_seed.empty()) {
    // Written before switch.seeds: one selection, seeded with switch.seed.
    const std::uint64_t seed =
        j.contains("settings") ? j.at("settings").value("seed", std::uint64_t{0}) : 0;
    o.per_seed.push_back({seed, o.found, o.t_switch, o.prefix_steps});
    o.median_seed = 0;
  }
  if (o.median_seed < 0 || o.median_seed >= static_cast<int>(o.per_seed.size())) {
    throw Error("switch_time.json: median_seed " + std::to_string(o.median_seed) +
                " is not one of its " + std::to_string(o.per_seed.size()) + " seeds");
  }
  return o;
}

std::string format_switch_range(const SwitchTimeOutcome& o) {
  std::ostringstream out;
  out << "N_s = " << o.prefix_steps;
  if (o.per_seed.size() > 1) {
    const switching::PrefixSpread spread = switching::prefix_spread(seed_prefixes(o));
    out << ", range " << spread.min << ".." << spread.max << " over " << o.per_seed.size()
        << " seeds";
  }
  return out.str();
}

std::string format_switch_time(const SwitchTimeOutcome& o) {
  std::ostringstream out;
  if (o.found) {
    out << "t_s* = " << o.t_switch << ": prefix N_s = " << o.prefix_steps << " of " << o.chain_steps
        << " steps (" << o.reason << ")";
  } else {
    out << "no step meets the rule (" << o.reason << "); fallback prefix N_s = " << o.prefix_steps
        << " (t_s = " << o.t_switch << ")";
  }
  if (o.per_seed.size() > 1) {
    const switching::PrefixSpread spread = switching::prefix_spread(seed_prefixes(o));
    out << "; median over " << o.per_seed.size() << " seeds, N_s " << spread.min << ".."
        << spread.max << ":";
    for (size_t i = 0; i < o.per_seed.size(); ++i) {
      out << (i == 0 ? " " : ", ") << o.per_seed[i].prefix_steps
          << (o.per_seed[i].found ? "" : " (fallback)");
    }
  }
  out << "; " << o.observations << " observations x " << o.samples << " chains";
  return out.str();
}

}  // namespace hcp::experiment
