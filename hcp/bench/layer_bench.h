// The per-layer half of `hcp bench` (bench.layers: true; docs/benchmarks.md, "Per layer"): each
// distinct convolution of each UNet of bench.networks timed alone under aten, gemm and auto, so
// that auto's rule (conv1d_gemm.h) can be checked shape by shape on this machine:
//   - inference rows: one call without autograd at each of bench.network_batch_sizes;
//   - training rows: one call and its backward (input, weight and bias gradients) at each of
//     bench.train_batch_sizes.
// The three conv_impls' calls are interleaved; each row says which path auto took and how its
// time compares with the faster of aten and gemm. Upsample1d's transposed convolution and the
// final 1x1 projection run aten under every conv_impl and have no rows.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "hcp/bench/bench_settings.h"
#include "hcp/bench/network_bench.h"
#include "hcp/models/unet_layers.h"

namespace hcp::bench {

struct LayerRow {
  std::string network;  ///< the bench.networks entry
  models::UnetConvLayer layer;
  int copies = 1;    ///< layers of this network with the same shape (timed once)
  std::string mode;  ///< inference | training
  std::int64_t batch = 1;
  double aten_ms = 0.0, gemm_ms = 0.0, auto_ms = 0.0;  ///< medians
  std::string auto_path;  ///< the kernel auto took: aten | blas | skinny
};

std::vector<LayerRow> run_layer_bench(const std::vector<NetworkEntry>& entries,
                                      const BenchSettings& settings, std::int64_t action_dim,
                                      std::uint64_t seed);

std::string layer_table(const std::vector<LayerRow>& rows);
/// The rows as a JSON array (bench.json's "layers").
std::string layer_json_rows(const std::vector<LayerRow>& rows);

}  // namespace hcp::bench
