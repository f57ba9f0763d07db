#include "hcp/bench/layer_bench.h"

#include <torch/torch.h>

#include <algorithm>
#include <cstdio>
#include <functional>
#include <nlohmann/json.hpp>
#include <optional>

#include "hcp/core/quantile.h"
#include "hcp/core/seeding.h"
#include "hcp/models/conv1d_gemm.h"

namespace hcp::bench {
namespace {

const char* path_name(models::ConvPath path) {
  switch (path) {
    case models::ConvPath::gemm_blas:
      return "blas";
    case models::ConvPath::gemm_skinny:
      return "skinny";
    case models::ConvPath::gemm_skinny_bf16:
      return "skinny-bf16";
    case models::ConvPath::aten:
      break;
  }
  return "aten";
}

bool same_shape(const models::UnetConvLayer& a, const models::UnetConvLayer& b) {
  return a.c_in == b.c_in && a.c_out == b.c_out && a.kernel == b.kernel && a.stride == b.stride &&
         a.padding == b.padding && a.length == b.length;
}

// The distinct shapes of a network's conv1d_gemm layers, each with its number of copies.
std::vector<std::pair<models::UnetConvLayer, int>> distinct_layers(const NetworkEntry& entry,
                                                                   std::int64_t action_dim) {
  std::vector<std::pair<models::UnetConvLayer, int>> out;
  for (const auto& layer : models::unet_conv_layers(entry.unet, action_dim, entry.horizon)) {
    if (layer.aten_only) continue;
    auto it = std::find_if(out.begin(), out.end(),
                           [&](const auto& seen) { return same_shape(seen.first, layer); });
    if (it == out.end()) {
      out.emplace_back(layer, 1);
    } else {
      ++it->second;
    }
  }
  return out;
}

// One layer at one batch and mode, its three conv_impls interleaved.
LayerRow time_layer(const NetworkEntry& entry, const models::UnetConvLayer& layer, int copies,
                    bool training, std::int64_t batch, const BenchSettings& settings) {
  const models::ConvImpl impls[3] = {models::ConvImpl::aten, models::ConvImpl::gemm,
                                     models::ConvImpl::automatic};
  const torch::Tensor x = torch::randn({batch, layer.c_in, layer.length}).requires_grad_(training);
  const torch::Tensor w =
      (torch::randn({layer.c_out, layer.c_in, layer.kernel}) * 0.05).requires_grad_(training);
  const torch::Tensor b = torch::randn({layer.c_out}).requires_grad_(training);
  const torch::Tensor g = torch::randn({batch, layer.c_out, layer.output_length()});
  std::vector<std::function<void()>> calls;
  for (const models::ConvImpl impl : impls) {
    calls.push_back([&, impl] {
      if (!training) {
        torch::NoGradGuard no_grad;
        (void)models::conv1d(x, w, b, layer.stride, layer.padding, impl);
        return;
      }
      const torch::Tensor y = models::conv1d(x, w, b, layer.stride, layer.padding, impl);
      (void)torch::autograd::grad({y}, {x, w, b}, {g});
    });
  }
  const auto ms = time_interleaved(calls, settings.warmup, settings.calls);
  LayerRow row;
  row.network = entry.label;
  row.layer = layer;
  row.copies = copies;
  row.mode = training ? "training" : "inference";
  row.batch = batch;
  row.aten_ms = quantile(ms[0], 0.5);
  row.gemm_ms = quantile(ms[1], 0.5);
  row.auto_ms = quantile(ms[2], 0.5);
  {
    std::optional<torch::NoGradGuard> no_grad;
    if (!training) no_grad.emplace();
    row.auto_path = path_name(
        models::conv1d_path(x, w, layer.stride, layer.padding, models::ConvImpl::automatic));
  }
  return row;
}

}  // namespace

std::vector<LayerRow> run_layer_bench(const std::vector<NetworkEntry>& entries,
                                      const BenchSettings& settings, std::int64_t action_dim,
                                      std::uint64_t seed) {
  std::vector<LayerRow> rows;
  for (const NetworkEntry& entry : entries) {
    seed_torch(derive_seed(seed, "bench.layers." + entry.label));
    for (const auto& [layer, copies] : distinct_layers(entry, action_dim)) {
      for (const std::int64_t batch : settings.network_batch_sizes) {
        rows.push_back(time_layer(entry, layer, copies, false, batch, settings));
      }
      for (const std::int64_t batch : settings.train_batch_sizes) {
        rows.push_back(time_layer(entry, layer, copies, true, batch, settings));
      }
    }
  }
  return rows;
}

std::string layer_table(const std::vector<LayerRow>& rows) {
  std::size_t width = 7;
  for (const auto& r : rows) width = std::max(width, r.network.size());
  std::string out;
  char line[512];
  std::snprintf(line, sizeof line, "%-*s  %-20s  %-15s  %3s  %-9s  %5s  %9s  %9s  %9s  %-6s  %7s\n",
                static_cast<int>(width), "network", "layer", "C_in>C_out k/s", "T", "mode", "batch",
                "aten ms", "gemm ms", "auto ms", "auto", "/ best");
  out += line;
  for (const auto& r : rows) {
    char shape[64];
    std::snprintf(shape, sizeof shape, "%lld>%lld %lld/%lld", static_cast<long long>(r.layer.c_in),
                  static_cast<long long>(r.layer.c_out), static_cast<long long>(r.layer.kernel),
                  static_cast<long long>(r.layer.stride));
    const std::string where = r.layer.where + (r.copies > 1 ? " x" + std::to_string(r.copies) : "");
    std::snprintf(line, sizeof line,
                  "%-*s  %-20s  %-15s  %3lld  %-9s  %5lld  %9.3f  %9.3f  %9.3f  %-6s  %7.3f\n",
                  static_cast<int>(width), r.network.c_str(), where.c_str(), shape,
                  static_cast<long long>(r.layer.length), r.mode.c_str(),
                  static_cast<long long>(r.batch), r.aten_ms, r.gemm_ms, r.auto_ms,
                  r.auto_path.c_str(), r.auto_ms / std::min(r.aten_ms, r.gemm_ms));
    out += line;
  }
  return out;
}

std::string layer_json_rows(const std::vector<LayerRow>& rows) {
  nlohmann::ordered_json j = nlohmann::ordered_json::array();
  for (const auto& r : rows) {
    j.push_back({{"network", r.network},
                 {"layer", r.layer.where},
                 {"copies", r.copies},
                 {"c_in", r.layer.c_in},
                 {"c_out", r.layer.c_out},
                 {"kernel", r.layer.kernel},
                 {"stride", r.layer.stride},
                 {"length", r.layer.length},
                 {"mode", r.mode},
                 {"batch", r.batch},
                 {"aten_ms", r.aten_ms},
                 {"gemm_ms", r.gemm_ms},
                 {"auto_ms", r.auto_ms},
                 {"auto_path", r.auto_path}});
  }
  return j.dump();
}

}  // namespace hcp::bench
