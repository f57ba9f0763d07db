// The `bench:` section of `hcp bench`: which samplers to time and how (docs/benchmarks.md: NFE
// and the wall-clock time to generate one action sequence, median and p90 after warm-up).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "hcp/core/settings_io.h"
#include "hcp/models/unet_settings.h"

namespace hcp::bench {

struct BenchSettings {
  /// Samplers to time, each "FRAGMENT [key=value ...]": a configs/sampler/ fragment (its
  /// `sampler:` section) and overrides of that section, e.g. "sampler/hcp prefix_steps=5".
  std::vector<std::string> samplers{"sampler/ddpm", "sampler/ddim", "sampler/hcp",
                                    "sampler/hcp_no_ts", "sampler/consistency"};
  std::vector<std::int64_t> batch_sizes{1, 8};  ///< action sequences per call (one row each)
  std::int64_t calls = 50;  ///< timed calls per sampler and batch size (figures use >= 50)
  std::int64_t warmup = 5;  ///< untimed calls first
  std::string baseline;     ///< the entry the ratios are relative to; empty = the first ddpm one
  bool torchscript = true;  ///< also time each sampler exported as TorchScript (hcp export)
  bool cuda_graph = true;   ///< on CUDA, also time each sampler replayed as a CUDA graph
  /// Also time each sampler's eager policy with these weight precisions (policy.unet.weights:
  /// bf16 -> runtime "eager-bf16"), each row with its actions' RMS difference from fp32's.
  std::vector<models::WeightPrecision> weights;

  // The network bench (network_bench.h): one NFE and one training step per UNet and conv_impl.
  /// UNets to time, each "FRAGMENT [key=value ...]": a configs/policy/ fragment's `policy.unet`
  /// with overrides of that section, e.g. "policy/unet_small down_dims=[32,64,128]". Empty: off.
  std::vector<std::string> networks;
  std::vector<models::ConvImpl> conv_impls{models::ConvImpl::aten, models::ConvImpl::gemm,
                                           models::ConvImpl::automatic};
  /// Each network also with these weight precisions (policy.unet.weights): forward rows only
  /// for bf16, interleaved with the fp32 ones; the training rows are fp32's.
  std::vector<models::WeightPrecision> network_weights{models::WeightPrecision::fp32};
  std::vector<std::int64_t> network_batch_sizes{1, 8};   ///< forward (one NFE) rows
  std::vector<std::int64_t> train_batch_sizes{64, 256};  ///< training-step rows; empty: none
  std::int64_t train_calls = 3;                          ///< timed steps (after one untimed)
  std::int64_t distill_ode_steps = 8;  ///< teacher NFE per distillation step (distill.ode_steps)
  /// true: time each distinct convolution of bench.networks alone (layer_bench.h) instead of the
  /// whole UNets, at network_batch_sizes (inference) and train_batch_sizes (with its backward).
  bool layers = false;
};

template <class V>
void visit_fields(V& v, BenchSettings& s) {
  v.field("samplers", s.samplers);
  v.field("batch_sizes", s.batch_sizes);
  v.field("calls", s.calls, Rule().min(1));
  v.field("warmup", s.warmup, Rule().min(0));
  v.field("baseline", s.baseline);
  v.field("torchscript", s.torchscript);
  v.field("cuda_graph", s.cuda_graph);
  v.field("weights", s.weights);
  v.field("networks", s.networks);
  v.field("conv_impls", s.conv_impls);
  v.field("network_weights", s.network_weights);
  v.field("network_batch_sizes", s.network_batch_sizes);
  v.field("train_batch_sizes", s.train_batch_sizes);
  v.field("train_calls", s.train_calls, Rule().min(1));
  v.field("distill_ode_steps", s.distill_ode_steps, Rule().min(0));
  v.field("layers", s.layers);
}

}  // namespace hcp::bench
