// The network half of `hcp bench` (docs/benchmarks.md): each UNet of bench.networks under each
// conv_impl of bench.conv_impls, side by side in one run.
//   - forward rows: one NFE (the UNet alone, no autograd) at bench.network_batch_sizes;
//   - teacher-step rows: forward + backward + AdamW on the epsilon loss, at
//   bench.train_batch_sizes;
//   - distill-step rows: the same student step after distill_ode_steps teacher forwards without
//     autograd (the cost of the u = 0 consistency target, hcp/train/consistency_loss.h).
// Each row carries its floor: max(weight bytes / read bandwidth, FLOPs / sgemm rate), both
// measured here on this machine (MachineRates), and its time relative to the aten row. The
// conv_impls' calls are interleaved, one of each in turn, so that they share the machine's state.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "hcp/bench/bench_settings.h"
#include "hcp/models/unet_settings.h"

namespace hcp::bench {

/// What this machine can do on one thread set: streaming reads (a 256 MB sum) and a 1024^3
/// sgemm, each the best of several calls.
struct MachineRates {
  double read_gb_s = 0.0;
  double sgemm_gflop_s = 0.0;
};
MachineRates measure_machine_rates();

/// ms[i]: the times of calls[i] after `warmup` untimed rounds, in `timed` rounds of one call of
/// each in turn (so that drift in a shared machine and allocator warm-up hit all of them alike).
std::vector<std::vector<double>> time_interleaved(const std::vector<std::function<void()>>& calls,
                                                  std::int64_t warmup, std::int64_t timed);

struct NetworkEntry {
  std::string label;  ///< the bench.networks entry as written
  models::UnetSettings unet;
  std::int64_t horizon = 16;
};

/// bench.networks resolved against configs/ (searched from `base_file`'s folder up, as samplers).
std::vector<NetworkEntry> resolve_network_entries(const BenchSettings& settings,
                                                  const std::string& base_file);

/// FLOPs (multiply-adds x 2) of one ConditionalUnet1D forward: convolutions and linears.
double unet_forward_flops(const models::UnetSettings& unet, std::int64_t input_dim,
                          std::int64_t global_cond_dim, std::int64_t horizon, std::int64_t batch);

/// The floor of one forward: max(4 x parameters bytes / read bandwidth, FLOPs / sgemm rate), ms.
double unet_floor_ms(const models::UnetSettings& unet, std::int64_t parameters,
                     std::int64_t input_dim, std::int64_t global_cond_dim, std::int64_t horizon,
                     std::int64_t batch, const MachineRates& rates);

struct NetworkRow {
  std::string label;
  std::string conv_impl;  ///< auto | aten | gemm
  std::string kind;       ///< forward | teacher step | distill step
  std::int64_t batch = 1;
  std::int64_t parameters = 0;
  double gflop = 0.0;  ///< per call
  double median_ms = 0.0;
  double p90_ms = 0.0;
  double floor_ms = 0.0;  ///< max(bytes / read bandwidth, FLOPs / sgemm rate)
  double vs_aten = 0.0;   ///< median / the aten row's median (same network, kind, batch); 0: none
};

/// Times every network x conv_impl x batch (see the header comment). Untrained weights, seeded.
std::vector<NetworkRow> run_network_bench(const std::vector<NetworkEntry>& entries,
                                          const BenchSettings& settings, std::int64_t action_dim,
                                          std::int64_t global_cond_dim, const MachineRates& rates,
                                          std::uint64_t seed);

std::string network_table(const std::vector<NetworkRow>& rows, const MachineRates& rates);
/// The rows as a JSON array (for bench.json).
std::string network_json_rows(const std::vector<NetworkRow>& rows);

}  // namespace hcp::bench
