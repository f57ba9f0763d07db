// The switch time t_s* of a trained teacher (`hcp switch-time` and the switch_time stage of
// `hcp run`; docs/switch_time.md, the paper's Sec. IV-C): the teacher's reverse DDPM chains for a
// set of observations, the per-step curves of hcp/switching averaged over the observations, the
// earliest-t rule, and the files: switch_time.json, curves.csv, phases.png (the paper's Fig.
// "areas"), curves_seed<i>.csv.
// The whole selection runs once per seed (`switch.seeds`, the same observations, other chain
// noise) and the median N_s is the result (hcp/switching/selection_seeds.h).
//
// Two phases, so that bad input is refused before any folder is written: the constructor loads
// the teacher and gathers the observations; run() samples, selects and writes.
#pragma once

#include <c10/core/Device.h>

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "hcp/experiment/experiment_settings.h"
#include "hcp/switching/switch_rule.h"

namespace hcp::experiment {

/// The selection of one seed.
struct SwitchSeedResult {
  std::uint64_t seed = 0;             ///< the root of its chain noise (switching::selection_seed)
  bool found = false;                 ///< a step met all three criteria
  std::int64_t t_switch = -1;         ///< its t_s*
  std::int64_t prefix_steps = 0;      ///< its N_s (the fallback if not found)
};

/// found, t_switch, prefix_steps, reason and curves are those of the median seed.
struct SwitchTimeOutcome {
  bool found = false;                 ///< a step met all three criteria
  std::int64_t t_switch = -1;         ///< t_s*: the timestep the jump starts from
  std::int64_t prefix_steps = 0;      ///< N_s: ancestral steps to reach it (the fallback if not found)
  std::string reason;                 ///< the values at t_s*, or why no step qualified
  std::int64_t chain_steps = 0;       ///< N of the teacher's chain
  int observations = 0;
  int samples = 0;                    ///< chains per observation
  std::vector<SwitchSeedResult> per_seed;  ///< in seed order; one entry for a single seed
  int median_seed = 0;                ///< the entry of per_seed whose N_s is the (lower) median
  switching::SwitchCurves curves;     ///< of the median seed, averaged over the observations
  double seconds = 0.0;               ///< all seeds together
};

class SwitchTimeSelection {
 public:
  /// Uses settings.switch_time, settings.sampler (the chain's N), settings.dataset (source
  /// dataset) or settings.env (source env). Throws for a missing or mismatched checkpoint, a
  /// missing dataset, or a feature element outside the action chunk.
  SwitchTimeSelection(const ExperimentSettings& settings, const std::filesystem::path& teacher,
                      c10::Device device);
  ~SwitchTimeSelection();

  /// Samples and selects t_s* for every seed, takes the median N_s, writes switch_time.json and
  /// the median seed's curves.csv and (with OpenCV) phases.png into `out_dir` (created); with
  /// several seeds also every seed's curves as curves_seed<i>.csv.
  SwitchTimeOutcome run(const std::filesystem::path& out_dir);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// The outcome as switch_time.json holds it (curves excluded), and back. The JSON also holds
/// prefix_min and prefix_max over the seeds (for readers; from_json recomputes them). A file
/// without per_seed (written before switch.seeds) reads as one seed with the top-level values.
nlohmann::json switch_time_to_json(const SwitchTimeOutcome& outcome);
SwitchTimeOutcome switch_time_from_json(const nlohmann::json& json);

/// "t_s* = 55: prefix N_s = 25 of 80 steps (gap 0.61 >= 0.5, ...); over 3 seeds N_s 24..27: 25,
/// 24, 27; 8 observations x 256 chains", or the fallback line. One seed: no "over" part.
std::string format_switch_time(const SwitchTimeOutcome& outcome);

/// "N_s = 25, range 24..27 over 3 seeds" (one seed: "N_s = 25").
std::string format_switch_range(const SwitchTimeOutcome& outcome);

}  // namespace hcp::experiment
