#include "hcp/bench/network_bench.h"

#include <torch/torch.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <functional>
#include <nlohmann/json.hpp>
#include <sstream>

#include "hcp/bench/fragment_entry.h"
#include "hcp/core/config.h"
#include "hcp/core/error.h"
#include "hcp/core/quantile.h"
#include "hcp/core/seeding.h"
#include "hcp/models/conditional_unet1d.h"
#include "hcp/models/parameter_count.h"
#include "hcp/models/unet_layers.h"
#include "hcp/policy/policy_settings.h"

namespace hcp::bench {
namespace {

using Clock = std::chrono::steady_clock;

std::vector<double> time_calls(const std::function<void()>& call, std::int64_t warmup,
                               std::int64_t calls) {
  for (std::int64_t i = 0; i < warmup; ++i) call();
  std::vector<double> ms;
  for (std::int64_t i = 0; i < calls; ++i) {
    const auto t0 = Clock::now();
    call();
    ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
  }
  return ms;
}

}  // namespace

std::vector<std::vector<double>> time_interleaved(const std::vector<std::function<void()>>& calls,
                                                  std::int64_t warmup, std::int64_t timed) {
  std::vector<std::vector<double>> ms(calls.size());
  for (std::int64_t w = 0; w < warmup; ++w) {
    for (const auto& call : calls) call();
  }
  for (std::int64_t c = 0; c < timed; ++c) {
    for (std::size_t i = 0; i < calls.size(); ++i) {
      const auto t0 = Clock::now();
      calls[i]();
      ms[i].push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
    }
  }
  return ms;
}

MachineRates measure_machine_rates() {
  torch::NoGradGuard no_grad;
  MachineRates r;
  // The best of several calls: the floor is what the machine can do, not what a noisy call got.
  const torch::Tensor big = torch::ones({64 * 1024 * 1024});  // 256 MB, far past any cache
  const auto read = time_calls([&] { (void)big.sum(); }, 1, 7);
  r.read_gb_s =
      static_cast<double>(big.numel()) * 4.0 / (*std::min_element(read.begin(), read.end()) * 1e6);
  const torch::Tensor a = torch::randn({1024, 1024});
  const auto mm = time_calls([&] { (void)torch::mm(a, a); }, 2, 10);
  r.sgemm_gflop_s =
      2.0 * 1024.0 * 1024.0 * 1024.0 / (*std::min_element(mm.begin(), mm.end()) * 1e6);
  return r;
}

std::vector<NetworkEntry> resolve_network_entries(const BenchSettings& settings,
                                                  const std::string& base_file) {
  std::vector<NetworkEntry> out;
  for (const std::string& entry : settings.networks) {
    const FragmentEntry parsed_entry =
        parse_fragment_entry(entry, "bench.networks", "policy", "policy/unet_small");
    const std::string& fragment = parsed_entry.fragment;
    std::vector<std::string> overrides;
    for (const std::string& o : parsed_entry.overrides) overrides.push_back("policy.unet." + o);
    try {
      const Config config =
          load_config_text("defaults: [" + fragment + "]\n", base_file, overrides);
      if (!config.root()["policy"] || !config.root()["policy"]["unet"]) {
        throw ConfigError(fragment + ": no policy.unet section");
      }
      const auto parsed = parse_section<policy::DiffusionPolicySettings>(config, "policy");
      out.push_back({entry, parsed.unet, parsed.horizon});
    } catch (const ConfigError& e) {
      throw ConfigError("bench.networks: '" + entry + "': " + e.what());
    }
  }
  return out;
}

double unet_forward_flops(const models::UnetSettings& unet, std::int64_t input_dim,
                          std::int64_t global_cond_dim, std::int64_t horizon, std::int64_t batch) {
  const std::int64_t d = unet.diffusion_step_embed_dim;
  double f = 2.0 * static_cast<double>(batch * (d * 4 * d + 4 * d * d));  // step encoder
  const std::int64_t cond_dim = d + global_cond_dim;
  const std::int64_t film = unet.cond_predict_scale ? 2 : 1;
  for (const models::UnetConvLayer& layer : models::unet_conv_layers(unet, input_dim, horizon)) {
    f += layer.flops(batch);
    // A residual block's FiLM Linear.
    if (layer.ends_block) f += 2.0 * static_cast<double>(batch * cond_dim * film * layer.c_out);
  }
  return f;
}

double unet_floor_ms(const models::UnetSettings& unet, std::int64_t parameters,
                     std::int64_t input_dim, std::int64_t global_cond_dim, std::int64_t horizon,
                     std::int64_t batch, const MachineRates& rates) {
  const double flops = unet_forward_flops(unet, input_dim, global_cond_dim, horizon, batch);
  return std::max(4.0 * static_cast<double>(parameters) / (rates.read_gb_s * 1e6),
                  flops / (rates.sgemm_gflop_s * 1e6));
}

namespace {

// The larger of the time to stream `bytes` and the time to compute `flops` at the machine's rates.
double network_floor_ms(const MachineRates& rates, double bytes, double flops) {
  return std::max(bytes / (rates.read_gb_s * 1e6), flops / (rates.sgemm_gflop_s * 1e6));
}

// One network variant of the bench: its conv_impl and weights.
struct NetworkVariant {
  models::ConvImpl impl;
  models::WeightPrecision weights;
  std::string label;  ///< "auto", "auto bf16"
};

// The variants: every conv_impl, and with each of bench.network_weights (fp32 first; bf16 for
// auto and gemm).
std::vector<NetworkVariant> network_variants(const BenchSettings& settings) {
  std::vector<NetworkVariant> variants;
  for (const models::WeightPrecision w : settings.network_weights) {
    for (const models::ConvImpl impl : settings.conv_impls) {
      const bool fp32 = w == models::WeightPrecision::fp32;
      if (!fp32 && impl == models::ConvImpl::aten) continue;  // LibTorch's kernels: fp32 only
      variants.push_back(
          {impl, w, std::string(enum_name(impl)) + (fp32 ? "" : std::string(" ") + enum_name(w))});
    }
  }
  return variants;
}

// One bench.networks entry under test: its networks (one per variant, equal initial weights)
// and what its rows name.
struct NetworkBenchSubject {
  const NetworkEntry& entry;
  const std::vector<NetworkVariant>& variants;
  std::int64_t action_dim;
  std::int64_t global_cond_dim;
  std::vector<models::ConditionalUnet1D> nets;
  std::int64_t params = 0;

  // One row per network in `which` (indices of the variants), with its timings `ms`.
  void add_rows(std::vector<NetworkRow>& rows, const char* kind, std::int64_t batch, double flops,
                double floor, const std::vector<std::size_t>& which,
                const std::vector<std::vector<double>>& ms) const {
    for (std::size_t j = 0; j < which.size(); ++j) {
      NetworkRow row;
      row.label = entry.label;
      row.conv_impl = variants[which[j]].label;
      row.kind = kind;
      row.batch = batch;
      row.parameters = params;
      row.gflop = flops / 1e9;
      row.median_ms = quantile(ms[j], 0.5);
      row.p90_ms = quantile(ms[j], 0.9);
      row.floor_ms = floor;
      rows.push_back(row);
    }
  }
  // The FLOPs of one forward call of the entry's network at `batch`.
  double forward_flops(std::int64_t batch) const {
    return unet_forward_flops(entry.unet, action_dim, global_cond_dim, entry.horizon, batch);
  }
};

// The forward rows of every variant at each of bench.network_batch_sizes.
void bench_network_forward(NetworkBenchSubject& subject, const BenchSettings& settings,
                           const MachineRates& rates, const std::vector<std::size_t>& all,
                           std::vector<NetworkRow>& rows) {
  const NetworkEntry& entry = subject.entry;
  const std::int64_t action_dim = subject.action_dim, global_cond_dim = subject.global_cond_dim;
  for (const std::int64_t batch : settings.network_batch_sizes) {
    torch::NoGradGuard no_grad;
    const torch::Tensor x = torch::randn({batch, entry.horizon, action_dim});
    const torch::Tensor t = torch::full({batch}, 10.0);
    const torch::Tensor cond = torch::randn({batch, global_cond_dim});
    std::vector<std::function<void()>> calls;
    for (auto& net : subject.nets) {
      calls.push_back([&, net]() mutable { (void)net->forward(x, t, cond); });
    }
    const double flops = subject.forward_flops(batch);
    subject.add_rows(rows, "forward", batch, flops,
                     unet_floor_ms(entry.unet, subject.params, action_dim, global_cond_dim,
                                   entry.horizon, batch, rates),
                     all, time_interleaved(calls, settings.warmup, settings.calls));
  }
}

// The teacher and distill training-step rows of the fp32 variants (`trainable`) at each of
// bench.train_batch_sizes.
void bench_network_training(NetworkBenchSubject& subject, const BenchSettings& settings,
                            const MachineRates& rates, const std::vector<std::size_t>& trainable,
                            std::vector<NetworkRow>& rows) {
  const NetworkEntry& entry = subject.entry;
  std::vector<models::ConditionalUnet1D>& nets = subject.nets;
  const double bytes = 4.0 * static_cast<double>(subject.params);
  for (const std::int64_t batch : settings.train_batch_sizes) {
    if (trainable.empty()) break;
    const torch::Tensor x = torch::randn({batch, entry.horizon, subject.action_dim});
    const torch::Tensor noise = torch::randn_like(x);
    const torch::Tensor t = torch::randint(0, 100, {batch}, torch::kInt64);
    const torch::Tensor cond = torch::randn({batch, subject.global_cond_dim});
    std::vector<std::unique_ptr<torch::optim::AdamW>> optimizers;
    for (auto& net : nets) {
      optimizers.push_back(std::make_unique<torch::optim::AdamW>(net->parameters(),
                                                                 torch::optim::AdamWOptions(1e-4)));
    }
    auto student_step = [&](std::size_t i) {
      optimizers[i]->zero_grad();
      torch::mse_loss(nets[i]->forward(x, t, cond), noise).backward();
      optimizers[i]->step();
    };
    auto distill_step = [&](std::size_t i) {
      {
        torch::NoGradGuard no_grad;
        torch::Tensor y = x;
        for (std::int64_t s = 0; s < settings.distill_ode_steps; ++s) {
          y = y - 0.01 * nets[i]->forward(y, t, cond);
        }
      }
      student_step(i);
    };
    std::vector<std::function<void()>> teacher_calls, distill_calls;
    for (const std::size_t i : trainable) {
      teacher_calls.push_back([&, i] { student_step(i); });
      distill_calls.push_back([&, i] { distill_step(i); });
    }
    const double flops = subject.forward_flops(batch);
    // Backward costs two forwards (input and weight gradients); AdamW reads and writes the
    // weights, their gradients and both moments: ~7 passes over the parameter bytes.
    const double step_floor = network_floor_ms(rates, 7.0 * bytes, 3.0 * flops);
    const std::int64_t warmup = 2;  // the allocator's first large blocks come and go
    subject.add_rows(rows, "teacher step", batch, 3.0 * flops, step_floor, trainable,
                     time_interleaved(teacher_calls, warmup, settings.train_calls));
    if (settings.distill_ode_steps > 0) {
      const double n = static_cast<double>(settings.distill_ode_steps);
      subject.add_rows(rows, "distill step", batch, (3.0 + n) * flops,
                       step_floor + network_floor_ms(rates, n * bytes, n * flops), trainable,
                       time_interleaved(distill_calls, warmup, settings.train_calls));
    }
  }
}

}  // namespace

std::vector<NetworkRow> run_network_bench(const std::vector<NetworkEntry>& entries,
                                          const BenchSettings& settings, std::int64_t action_dim,
                                          std::int64_t global_cond_dim, const MachineRates& rates,
                                          std::uint64_t seed) {
  std::vector<NetworkRow> rows;
  // The variants: every conv_impl, and with each of bench.network_weights (fp32 first; bf16 for
  // auto and gemm); the training rows take the fp32 ones only (bf16 is for inference).
  const std::vector<NetworkVariant> variants = network_variants(settings);
  std::vector<std::size_t> all, trainable;
  for (std::size_t i = 0; i < variants.size(); ++i) {
    all.push_back(i);
    if (variants[i].weights == models::WeightPrecision::fp32) trainable.push_back(i);
  }
  for (const NetworkEntry& entry : entries) {
    if (entry.unet.weights != models::WeightPrecision::fp32) {
      throw ConfigError("bench.networks: '" + entry.label +
                        "' sets weights; the network bench takes them from bench.network_weights");
    }
    // One network per variant, equal initial weights. Their calls are interleaved (one call of
    // each in turn), so drift in the machine's speed and allocator warm-up hit every one alike.
    NetworkBenchSubject subject{entry, variants, action_dim, global_cond_dim, {}};
    for (const NetworkVariant& v : variants) {
      models::UnetSettings unet = entry.unet;
      unet.conv_impl = v.impl;
      unet.weights = v.weights;
      seed_torch(derive_seed(seed, "bench.networks." + entry.label));
      subject.nets.emplace_back(action_dim, global_cond_dim, unet);
    }
    subject.params = models::count_parameters(*subject.nets.front());
    bench_network_forward(subject, settings, rates, all, rows);
    bench_network_training(subject, settings, rates, trainable, rows);
  }
  // vs_aten: against the aten row of the same network, kind and batch.
  for (NetworkRow& r : rows) {
    for (const NetworkRow& a : rows) {
      if (a.conv_impl == "aten" && a.label == r.label && a.kind == r.kind && a.batch == r.batch) {
        r.vs_aten = r.median_ms / a.median_ms;
      }
    }
  }
  return rows;
}

std::string network_table(const std::vector<NetworkRow>& rows, const MachineRates& rates) {
  size_t width = 7;
  for (const auto& r : rows) width = std::max(width, r.label.size());
  std::string out;
  char line[512];
  std::snprintf(line, sizeof line,
                "machine: %.1f GB/s streaming read, %.1f GFLOP/s sgemm (best of several calls, "
                "measured now)\n",
                rates.read_gb_s, rates.sgemm_gflop_s);
  out += line;
  std::snprintf(line, sizeof line, "%-*s  %-4s  %-12s  %5s  %10s  %8s  %10s  %10s  %9s  %7s  %7s\n",
                static_cast<int>(width), "network", "conv", "kind", "batch", "parameters", "GFLOP",
                "median ms", "p90 ms", "floor ms", "x floor", "vs aten");
  out += line;
  for (const auto& r : rows) {
    char vs[32] = "-";
    if (r.vs_aten > 0.0) std::snprintf(vs, sizeof vs, "%.3f", r.vs_aten);
    std::snprintf(line, sizeof line,
                  "%-*s  %-4s  %-12s  %5lld  %10lld  %8.3f  %10.3f  %10.3f  %9.3f  %7.2f  %7s\n",
                  static_cast<int>(width), r.label.c_str(), r.conv_impl.c_str(), r.kind.c_str(),
                  static_cast<long long>(r.batch), static_cast<long long>(r.parameters), r.gflop,
                  r.median_ms, r.p90_ms, r.floor_ms, r.median_ms / r.floor_ms, vs);
    out += line;
  }
  return out;
}

std::string network_json_rows(const std::vector<NetworkRow>& rows) {
  nlohmann::ordered_json j = nlohmann::ordered_json::array();
  for (const auto& r : rows) {
    j.push_back({{"network", r.label},
                 {"conv_impl", r.conv_impl},
                 {"kind", r.kind},
                 {"batch", r.batch},
                 {"parameters", r.parameters},
                 {"gflop", r.gflop},
                 {"median_ms", r.median_ms},
                 {"p90_ms", r.p90_ms},
                 {"floor_ms", r.floor_ms},
                 {"vs_aten", r.vs_aten > 0.0 ? nlohmann::ordered_json(r.vs_aten) : nullptr}});
  }
  return j.dump();
}

}  // namespace hcp::bench
