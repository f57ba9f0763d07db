// eval.json of an evaluation (`hcp eval`, the evaluation stages of `hcp run`): the metrics of
// docs/evaluation.md and every episode, and the metrics read back (the pipeline's cache).
#pragma once

#include <nlohmann/json.hpp>

#include "hcp/eval/episode_record.h"
#include "hcp/eval/rollout_metrics.h"

namespace hcp::eval {

/// Latency of one action sequence at batch 1 (RolloutSettings::latency_calls).
struct SingleEnvLatency {
  int calls = 0;           ///< timed calls (after warm-up); 0 = not measured
  double median_ms = 0.0;
  double p90_ms = 0.0;
};

nlohmann::json metrics_to_json(const RolloutMetrics& m);
/// Throws nlohmann::json::exception when a field is missing or has the wrong type.
RolloutMetrics metrics_from_json(const nlohmann::json& j);

nlohmann::json latency_to_json(const SingleEnvLatency& l);
SingleEnvLatency latency_from_json(const nlohmann::json& j);

/// One entry per episode: index, seed, success, timed_out, steps, mode, mode_name, calls, NFE,
/// wall time and the env's last info.
nlohmann::json episodes_to_json(const RolloutResult& result);

}  // namespace hcp::eval
