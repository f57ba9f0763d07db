// `hcp bench`: the latency of every sampler of the family on the same networks
// (docs/benchmarks.md): NFE, the wall-clock time of one predict_action call (observation
// normalization, encoders, sampler loop, unnormalization) as median and p90 over `calls` calls
// after `warmup`, at each batch size, CUDA synchronised after every call; the time per NFE; and
// the ratio to a baseline (the DDPM teacher). Timing only: untrained weights give the same
// figures.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "hcp/bench/bench_settings.h"
#include "hcp/data/normalizer.h"
#include "hcp/policy/hybrid_policy.h"
#include "hcp/policy/sampler.h"

namespace hcp::bench {

/// One sampler to time.
struct BenchEntry {
  std::string label;  ///< as given in bench.samplers
  policy::SamplerSettings sampler;
};

/// One sampler at one batch size.
struct BenchRow {
  std::string label;
  std::string type;
  /// eager (the C++ policy) | torchscript (its exported module, hcp_ops kind) | torchscript-aten
  /// (the aten-only archive) | eager-bf16 (policy.unet.weights: bf16, bench.weights) | cuda-graph
  /// (the C++ policy replaying its loop as a CUDA graph, runtime.cuda_graph)
  std::string runtime = "eager";
  std::int64_t batch = 1;
  policy::SamplerNfe nfe;
  double median_ms = 0.0;  ///< per call (one action sequence per batch element)
  double p90_ms = 0.0;
  double ms_per_nfe = 0.0;  ///< median_ms / NFE
  double time_ratio = 0.0;  ///< median_ms / the baseline's median_ms at the same batch size
  double speedup = 0.0;     ///< 1 / time_ratio
  double vs_eager = 0.0;    ///< other runtimes: median_ms / the eager row's (same sampler, batch)
  double floor_ms_per_nfe = 0.0;  ///< one UNet forward's floor at this batch (network_bench.h)
  /// eager-bf16: the RMS difference of its actions from the fp32 policy's over `calls` calls with
  /// the same noise, in normalized action units ([-1, 1]); 0 elsewhere.
  double rms_vs_fp32 = 0.0;
};

/// Another runtime's policy of the same sampler, timed as an extra row after the eager one.
struct BenchExport {
  std::string runtime;  ///< the rows' `runtime`
  std::unique_ptr<policy::Policy> policy;
};

/// Turns an eager policy into other runtimes' policies of the same sampler (the TorchScript
/// archives of hcp/exporting/, one per kind).
using BenchExporter = std::function<std::vector<BenchExport>(const policy::HybridPolicy&)>;

/// bench.samplers resolved: each "FRAGMENT [key=value ...]" becomes the `sampler:` section of
/// that configs/ fragment (searched from `base_file`'s folder up, then $HCP_CONFIG_PATH, then the
/// embedded copies) with the overrides applied to that section. Throws ConfigError naming the
/// entry, the file and the key.
std::vector<BenchEntry> resolve_bench_entries(const BenchSettings& settings,
                                              const std::string& base_file);

/// Times every entry at every batch size with the same models (see the header comment). The
/// baseline is `settings.baseline` (a label) or the first ddpm entry; without one the ratios are
/// 0. With an `exporter` (and bench.torchscript on) each sampler also gets a row per archive.
/// Throws ConfigError for a sampler the models cannot run (e.g. hcp without a student).
std::vector<BenchRow> run_bench(const policy::SamplerModels& models,
                                const data::Normalizer& normalizer,
                                const std::vector<BenchEntry>& entries,
                                const BenchSettings& settings, std::uint64_t seed,
                                const BenchExporter& exporter = nullptr);

/// The rows as a fixed-width table (label, type, batch, NFE, median, p90, ms/NFE, vs baseline).
std::string bench_table(const std::vector<BenchRow>& rows);

/// The rows and `meta` (name -> value strings: machine, device, threads, ...) as JSON.
/// `networks_json`: network_json_rows() of the network bench, or empty for none.
std::string bench_json(const std::vector<BenchRow>& rows,
                       const std::vector<std::pair<std::string, std::string>>& meta,
                       const std::vector<std::pair<std::string, std::string>>& sections = {});

}  // namespace hcp::bench
