#include "hcp/eval/eval_json.h"

namespace hcp::eval {

nlohmann::json metrics_to_json(const RolloutMetrics& m) {
  return {{"episodes", m.episodes},
          {"successes", m.successes},
          {"success_rate", m.success_rate},
          {"scored", m.scored},
          {"score", m.score},
          {"score_low", m.score_low},
          {"score_high", m.score_high},
          {"entropy_bits", m.diversity.entropy_bits},
          {"entropy_d3il", m.diversity.entropy_d3il},
          {"modes", m.diversity.distinct_modes},
          {"mode_histogram", m.diversity.histogram},
          {"nfe", m.nfe},
          {"call_ms_median", m.call_ms_median},
          {"call_ms_p90", m.call_ms_p90},
          {"timed_calls", m.timed_calls},
          {"mean_batch", m.mean_batch},
          {"episode_s_mean", m.episode_s_mean},
          {"steps_mean", m.steps_mean}};
}

RolloutMetrics metrics_from_json(const nlohmann::json& j) {
  RolloutMetrics m;
  m.episodes = j.at("episodes").get<int>();
  m.successes = j.at("successes").get<int>();
  m.success_rate = j.at("success_rate").get<double>();
  // Absent from eval.json files written before the Score existed.
  m.scored = j.value("scored", false);
  m.score = j.value("score", 0.0);
  m.score_low = j.value("score_low", 0.0);
  m.score_high = j.value("score_high", 0.0);
  m.diversity.entropy_bits = j.at("entropy_bits").get<double>();
  m.diversity.entropy_d3il = j.at("entropy_d3il").get<double>();
  m.diversity.distinct_modes = j.at("modes").get<int>();
  m.diversity.histogram = j.at("mode_histogram").get<std::vector<int>>();
  m.nfe = j.at("nfe").get<double>();
  m.call_ms_median = j.at("call_ms_median").get<double>();
  m.call_ms_p90 = j.at("call_ms_p90").get<double>();
  m.timed_calls = j.at("timed_calls").get<int>();
  m.mean_batch = j.at("mean_batch").get<double>();
  m.episode_s_mean = j.at("episode_s_mean").get<double>();
  m.steps_mean = j.at("steps_mean").get<double>();
  return m;
}

nlohmann::json latency_to_json(const SingleEnvLatency& l) {
  return {{"calls", l.calls}, {"median_ms", l.median_ms}, {"p90_ms", l.p90_ms}};
}

SingleEnvLatency latency_from_json(const nlohmann::json& j) {
  SingleEnvLatency l;
  l.calls = j.at("calls").get<int>();
  l.median_ms = j.at("median_ms").get<double>();
  l.p90_ms = j.at("p90_ms").get<double>();
  return l;
}

nlohmann::json episodes_to_json(const RolloutResult& result) {
  nlohmann::json out = nlohmann::json::array();
  for (const EpisodeRecord& e : result.episodes) {
    out.push_back({{"index", e.index},
                   {"seed", e.seed},
                   {"success", e.success},
                   {"timed_out", e.timed_out},
                   {"steps", e.steps},
                   {"max_reward", e.max_reward},
                   {"mode", e.mode.mode},
                   {"mode_name", e.mode.name},
                   {"policy_calls", e.policy_calls},
                   {"nfe", e.nfe},
                   {"wall_s", e.wall_s},
                   {"info", e.last_info}});
  }
  return out;
}

}  // namespace hcp::eval
