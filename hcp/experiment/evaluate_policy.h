// One evaluation of a trained policy in its env (`hcp eval` and the evaluation stages of
// `hcp run`): the vectorized rollouts of the `eval:` section, the metrics of docs/evaluation.md,
// the time per action sequence at batch 1, and the files: eval.json, rollouts.png (every rollout
// coloured by mode), videos/episode_<i>.mp4.
//
// Two phases, so that bad input is refused before any folder is written: the constructor loads
// the policy, the env and the labeller (throwing on a missing checkpoint, a sampler that needs a
// student, ...); run() rolls out and writes.
#pragma once

#include <c10/core/Device.h>

#include <filesystem>
#include <memory>
#include <string>

#include "hcp/core/progress.h"
#include "hcp/eval/eval_json.h"
#include "hcp/experiment/experiment_settings.h"

namespace hcp::experiment {

struct EvaluationOutcome {
  eval::RolloutMetrics metrics;    ///< over settings.eval.episodes
  eval::SingleEnvLatency latency;  ///< batch 1 (eval.latency_calls)
  double wall_s = 0.0;             ///< the batched rollouts
  /// The plan's jump times (SamplerPlan::jump_times) and those its student was not distilled
  /// for (train::untrained_jump_times): the table marks such a row.
  std::vector<std::int64_t> jump_times, untrained_jump_times;
};

/// The checkpoints a policy is built from (policy::load_policy): a teacher, or a student (which
/// holds its teacher), or both.
struct EvaluationCheckpoints {
  std::filesystem::path teacher;
  std::filesystem::path student;
};

class PolicyEvaluation {
 public:
  /// Uses settings.sampler, settings.env and settings.eval.
  PolicyEvaluation(const ExperimentSettings& settings, const EvaluationCheckpoints& checkpoints,
                   c10::Device device);
  ~PolicyEvaluation();

  /// NFE of one action sequence.
  int nfe() const;

  /// Rolls out, shows progress under `label`, writes eval.json (with `extra` merged in at the top
  /// level), rollouts.png and videos/ into `out_dir` (created).
  EvaluationOutcome run(const std::filesystem::path& out_dir, const std::string& label,
                        const nlohmann::json& extra = nlohmann::json::object(),
                        const ProgressSettings& progress = {});

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace hcp::experiment
