// The switch time t_s* of a trained teacher (`hcp switch-time` and the switch_time stage of
// `hcp run`; DESIGN §7, the paper's Sec. IV-C): the teacher's reverse DDPM chains for a set of
// observations, the per-step curves of hcp/switch averaged over the observations, the earliest-t
// rule, and the files: switch_time.json, curves.csv, phases.png (the paper's Fig. "areas").
//
// Two phases, so that bad input is refused before any folder is written: the constructor loads
// the teacher and gathers the observations; run() samples, selects and writes.
#pragma once

#include <c10/core/Device.h>

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>

#include <nlohmann/json.hpp>

#include "hcp/experiment/experiment_settings.h"
#include "hcp/switch/switch_rule.h"

namespace hcp {

struct SwitchTimeOutcome {
  bool found = false;                 ///< a step met all three criteria
  std::int64_t t_switch = -1;         ///< t_s*: the timestep the jump starts from
  std::int64_t prefix_steps = 0;      ///< N_s: ancestral steps to reach it (the fallback if not found)
  std::string reason;                 ///< the values at t_s*, or why no step qualified
  std::int64_t chain_steps = 0;       ///< N of the teacher's chain
  int observations = 0;
  int samples = 0;                    ///< chains per observation
  switching::SwitchCurves curves;     ///< averaged over the observations, sampling order
  double seconds = 0.0;
};

class SwitchTimeSelection {
 public:
  /// Uses settings.switch_time, settings.sampler (the chain's N), settings.dataset (source
  /// dataset) or settings.env (source env). Throws for a missing or mismatched checkpoint, a
  /// missing dataset, or a feature element outside the action chunk.
  SwitchTimeSelection(const ExperimentSettings& settings, const std::filesystem::path& teacher,
                      c10::Device device);
  ~SwitchTimeSelection();

  /// Samples, selects t_s*, writes switch_time.json, curves.csv and (with OpenCV) phases.png
  /// into `out_dir` (created).
  SwitchTimeOutcome run(const std::filesystem::path& out_dir);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// The outcome as switch_time.json holds it (curves excluded), and back.
nlohmann::json switch_time_to_json(const SwitchTimeOutcome& outcome);
SwitchTimeOutcome switch_time_from_json(const nlohmann::json& json);

/// "t_s* = 55 after 25 of 80 steps (gap 0.61 >= 0.5, ...)" or the fallback line.
std::string format_switch_time(const SwitchTimeOutcome& outcome);

}  // namespace hcp
