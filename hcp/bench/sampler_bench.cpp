#include "hcp/bench/sampler_bench.h"

#include <torch/torch.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <sstream>

#include "hcp/bench/fragment_entry.h"
#include "hcp/core/config.h"
#include "hcp/core/error.h"
#include "hcp/core/quantile.h"
#include "hcp/core/seeding.h"
#include "hcp/core/settings_io.h"
#include "hcp/core/text.h"
#include "hcp/policy/hybrid_policy.h"
#include "hcp/policy/obs_preprocess.h"
#include "hcp/policy/sampler_fragment.h"

namespace hcp::bench {
namespace {

// Observations of the right shapes (zeros; mid-grey images): [B, To, ...] per key.
policy::ObsBatch bench_obs(const policy::PolicyShape& shape, std::int64_t n_obs_steps,
                           std::int64_t batch) {
  policy::ObsBatch obs;
  for (const auto& spec : shape.obs) {
    std::vector<std::int64_t> sizes{batch, n_obs_steps};
    sizes.insert(sizes.end(), spec.shape.begin(), spec.shape.end());
    obs[spec.name] =
        spec.type == models::ObsKeyType::Rgb ? torch::full(sizes, 0.5f) : torch::zeros(sizes);
  }
  return obs;
}

void synchronize(c10::Device device) {
  if (device.is_cuda()) torch::cuda::synchronize();
}

// The RMS difference, in normalized action units, between `policy`'s actions with the networks'
// weights in `weights` and in fp32, over `calls` calls; call c draws its noise from the same
// generator seed in both.
double rms_vs_fp32(const policy::SamplerModels& models, const data::Normalizer& normalizer,
                   policy::Policy& policy, const policy::ObsBatch& obs, std::int64_t calls,
                   models::WeightPrecision weights, std::uint64_t seed) {
  double sum = 0.0;
  std::int64_t count = 0;
  for (std::int64_t c = 0; c < calls; ++c) {
    const std::uint64_t call_seed = derive_seed(seed, "call " + std::to_string(c));
    at::Generator g32 = policy::make_generator(call_seed), g16 = policy::make_generator(call_seed);
    policy::set_weight_precision(models, models::WeightPrecision::fp32);
    const torch::Tensor a32 = policy.predict_action(obs, g32).action;
    policy::set_weight_precision(models, weights);
    const torch::Tensor a16 = policy.predict_action(obs, g16).action;
    const torch::Tensor d = normalizer.normalize(data::Normalizer::kActionKey, a16) -
                            normalizer.normalize(data::Normalizer::kActionKey, a32);
    sum += d.to(torch::kFloat64).pow(2).sum().item<double>();
    count += d.numel();
  }
  return count > 0 ? std::sqrt(sum / static_cast<double>(count)) : 0.0;
}

}  // namespace

std::vector<BenchEntry> resolve_bench_entries(const BenchSettings& settings,
                                              const std::string& base_file) {
  std::vector<BenchEntry> out;
  for (const std::string& entry : settings.samplers) {
    const FragmentEntry parsed =
        parse_fragment_entry(entry, "bench.samplers", "sampler", "sampler/hcp");
    try {
      out.push_back(
          {entry, policy::sampler_from_fragment(parsed.fragment, parsed.overrides, base_file)});
    } catch (const ConfigError& e) {
      throw ConfigError("bench.samplers: '" + entry + "': " + e.what());
    }
  }
  return out;
}

namespace {

// Refuses an empty bench.batch_sizes and one that is not a batch size.
void check_sampler_bench_batches(const BenchSettings& settings) {
  if (settings.batch_sizes.empty()) throw ConfigError("bench.batch_sizes: no batch sizes");
  for (const std::int64_t b : settings.batch_sizes) {
    if (b < 1) {
      throw ConfigError("bench.batch_sizes: " + std::to_string(b) + " is not a batch size");
    }
  }
}

// The sampler whose eager rows the others are compared with: bench.baseline, else the first
// ddpm sampler (empty when there is none); refuses a baseline that is not a sampler's label.
std::string sampler_bench_baseline(const std::vector<BenchEntry>& entries,
                                   const BenchSettings& settings) {
  std::string baseline = settings.baseline;
  if (baseline.empty()) {
    for (const auto& e : entries) {
      if (e.sampler.type == "ddpm") {
        baseline = e.label;
        break;
      }
    }
  } else if (std::none_of(entries.begin(), entries.end(),
                          [&](const BenchEntry& e) { return e.label == baseline; })) {
    throw ConfigError("bench.baseline: '" + baseline + "' is not one of bench.samplers");
  }
  return baseline;
}

// One policy the bench times: a sampler in one runtime (and weight precision).
struct SamplerBenchSubject {
  const BenchEntry* entry;
  std::string runtime;
  policy::SamplerNfe nfe;
  std::unique_ptr<policy::Policy> policy;
  models::WeightPrecision weights = models::WeightPrecision::fp32;  ///< set on the models first
};

// Every policy, built (and validated) before any timing: each eager one, then its export, then
// (on CUDA) its CUDA-graph replay.
std::vector<SamplerBenchSubject> sampler_bench_subjects(const policy::SamplerModels& models,
                                                        const data::Normalizer& normalizer,
                                                        const std::vector<BenchEntry>& entries,
                                                        const BenchSettings& settings,
                                                        const BenchExporter& exporter) {
  std::vector<SamplerBenchSubject> subjects;
  for (const auto& e : entries) {
    auto eager = std::make_unique<policy::HybridPolicy>(models, normalizer, e.sampler);
    const policy::SamplerNfe nfe = eager->nfe();
    std::vector<BenchExport> exported;
    if (exporter && settings.torchscript) exported = exporter(*eager);
    subjects.push_back({&e, "eager", nfe, std::move(eager)});
    for (BenchExport& x : exported) subjects.push_back({&e, x.runtime, nfe, std::move(x.policy)});
    for (const models::WeightPrecision w : settings.weights) {
      if (w == models::WeightPrecision::fp32) continue;  // the eager row itself
      subjects.push_back({&e, std::string("eager-") + enum_name(w), nfe,
                          std::make_unique<policy::HybridPolicy>(models, normalizer, e.sampler),
                          w});
    }
    if (settings.cuda_graph && models.device.is_cuda()) {
      auto graph = std::make_unique<policy::HybridPolicy>(models, normalizer, e.sampler);
      graph->set_cuda_graph(true);
      subjects.push_back({&e, "cuda-graph", nfe, std::move(graph)});
    }
  }
  return subjects;
}

// The subject's row at this batch size: its timed calls on `obs` after the warm-up, and (for
// weights other than fp32) its actions' RMS difference to fp32's.
BenchRow time_sampler_subject(const policy::SamplerModels& models,
                              const data::Normalizer& normalizer, SamplerBenchSubject& subject,
                              const policy::ObsBatch& obs, std::int64_t batch,
                              const BenchSettings& settings, at::Generator& generator,
                              std::uint64_t seed) {
  policy::set_weight_precision(models, subject.weights);  // the networks are shared by the subjects
  // A graph's first call at a batch size captures it: never timed.
  const std::int64_t warmup =
      std::max<std::int64_t>(settings.warmup, subject.runtime == "cuda-graph" ? 1 : 0);
  for (std::int64_t w = 0; w < warmup; ++w) subject.policy->predict_action(obs, generator);
  synchronize(models.device);
  std::vector<double> ms;
  for (std::int64_t c = 0; c < settings.calls; ++c) {
    const auto t0 = std::chrono::steady_clock::now();
    subject.policy->predict_action(obs, generator);
    synchronize(models.device);
    ms.push_back(
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  }
  BenchRow row;
  row.label = subject.entry->label;
  row.type = subject.entry->sampler.type;
  row.runtime = subject.runtime;
  row.batch = batch;
  row.nfe = subject.nfe;
  row.median_ms = quantile(ms, 0.5);
  row.p90_ms = quantile(ms, 0.9);
  row.ms_per_nfe = row.nfe.total() > 0 ? row.median_ms / row.nfe.total() : 0.0;
  if (subject.weights != models::WeightPrecision::fp32) {
    row.rms_vs_fp32 = rms_vs_fp32(models, normalizer, *subject.policy, obs, settings.calls,
                                  subject.weights, derive_seed(seed, "bench.weights"));
  }
  policy::set_weight_precision(models, models::WeightPrecision::fp32);
  return row;
}

// Sets time_ratio and speedup of the rows from `first` on against the baseline's eager row
// among them, if there is one.
void set_sampler_bench_ratios(std::vector<BenchRow>& rows, size_t first,
                              const std::string& baseline) {
  const auto base =
      std::find_if(rows.begin() + static_cast<std::ptrdiff_t>(first), rows.end(),
                   [&](const BenchRow& r) { return r.label == baseline && r.runtime == "eager"; });
  for (size_t i = first; base != rows.end() && i < rows.size(); ++i) {
    rows[i].time_ratio = rows[i].median_ms / base->median_ms;
    rows[i].speedup = base->median_ms / rows[i].median_ms;
  }
}

}  // namespace

std::vector<BenchRow> run_bench(const policy::SamplerModels& models,
                                const data::Normalizer& normalizer,
                                const std::vector<BenchEntry>& entries,
                                const BenchSettings& settings, std::uint64_t seed,
                                const BenchExporter& exporter) {
  if (entries.empty()) return {};
  check_sampler_bench_batches(settings);
  const std::string baseline = sampler_bench_baseline(entries, settings);
  // Every policy is built (and validated) before any timing: each eager one, then its export,
  // then (on CUDA) its CUDA-graph replay.
  std::vector<SamplerBenchSubject> subjects =
      sampler_bench_subjects(models, normalizer, entries, settings, exporter);

  std::vector<BenchRow> rows;
  at::Generator generator = policy::make_generator(derive_seed(seed, "bench"));
  for (const std::int64_t batch : settings.batch_sizes) {
    const policy::ObsBatch obs =
        bench_obs(models.teacher->shape(), models.policy.n_obs_steps, batch);
    const size_t first = rows.size();
    for (SamplerBenchSubject& subject : subjects) {
      BenchRow row =
          time_sampler_subject(models, normalizer, subject, obs, batch, settings, generator, seed);
      if (row.runtime != "eager") {  // this sampler's eager row of this batch size
        const auto eager = std::find_if(
            rows.begin() + static_cast<std::ptrdiff_t>(first), rows.end(),
            [&](const BenchRow& r) { return r.label == row.label && r.runtime == "eager"; });
        if (eager != rows.end()) row.vs_eager = row.median_ms / eager->median_ms;
      }
      rows.push_back(row);
    }
    set_sampler_bench_ratios(rows, first, baseline);
  }
  return rows;
}

std::string bench_table(const std::vector<BenchRow>& rows) {
  size_t width = 7;
  for (const auto& r : rows) width = std::max(width, r.label.size());
  std::string out;
  char line[512];
  std::snprintf(line, sizeof line,
                "%-*s  %-11s  %-16s  %5s  %4s  %10s  %10s  %9s  %9s  %9s  %8s  %8s  %9s\n",
                static_cast<int>(width), "sampler", "type", "runtime", "batch", "NFE", "median ms",
                "p90 ms", "ms/NFE", "floor/NFE", "time/base", "speed-up", "vs eager", "RMS/fp32");
  out += line;
  for (const auto& r : rows) {
    char vs_eager[32] = "", floor[32] = "-", ratio[32] = "-", speedup[32] = "-", rms[32] = "";
    if (r.vs_eager > 0.0) std::snprintf(vs_eager, sizeof vs_eager, "%.3f", r.vs_eager);
    if (r.rms_vs_fp32 > 0.0) std::snprintf(rms, sizeof rms, "%.2e", r.rms_vs_fp32);
    if (r.floor_ms_per_nfe > 0.0) std::snprintf(floor, sizeof floor, "%.3f", r.floor_ms_per_nfe);
    if (r.time_ratio > 0.0) {  // without a baseline row there is nothing to divide by
      std::snprintf(ratio, sizeof ratio, "%.3f", r.time_ratio);
      std::snprintf(speedup, sizeof speedup, "%.1fx", r.speedup);
    }
    std::snprintf(
        line, sizeof line,
        "%-*s  %-11s  %-16s  %5lld  %4d  %10.3f  %10.3f  %9.3f  %9s  %9s  %8s  %8s  %9s\n",
        static_cast<int>(width), r.label.c_str(), r.type.c_str(), r.runtime.c_str(),
        static_cast<long long>(r.batch), r.nfe.total(), r.median_ms, r.p90_ms, r.ms_per_nfe, floor,
        ratio, speedup, vs_eager, rms);
    out += line;
  }
  return out;
}

std::string bench_json(const std::vector<BenchRow>& rows,
                       const std::vector<std::pair<std::string, std::string>>& meta,
                       const std::vector<std::pair<std::string, std::string>>& sections) {
  auto or_null = [](double v) {
    return v > 0.0 ? nlohmann::ordered_json(v) : nlohmann::ordered_json();
  };
  nlohmann::ordered_json j;
  for (const auto& [key, value] : meta) j["meta"][key] = value;
  j["rows"] = nlohmann::ordered_json::array();
  for (const auto& r : rows) {
    j["rows"].push_back({{"label", r.label},
                         {"type", r.type},
                         {"runtime", r.runtime},
                         {"batch", r.batch},
                         {"nfe", r.nfe.total()},
                         {"nfe_teacher", r.nfe.teacher},
                         {"nfe_student", r.nfe.student},
                         {"median_ms", r.median_ms},
                         {"p90_ms", r.p90_ms},
                         {"ms_per_nfe", r.ms_per_nfe},
                         {"floor_ms_per_nfe", or_null(r.floor_ms_per_nfe)},
                         {"time_ratio", or_null(r.time_ratio)},
                         {"speedup", or_null(r.speedup)},
                         {"vs_eager", r.vs_eager},
                         {"rms_vs_fp32", r.rms_vs_fp32}});
  }
  for (const auto& [name, json] : sections) j[name] = nlohmann::ordered_json::parse(json);
  return j.dump(2) + "\n";
}

}  // namespace hcp::bench
