// Several Linear layers that read the same input, run as one matrix product. The UNet's FiLM
// encoders (one Linear(Mish(cond)) per residual block, 14 in DP's UNet) all read the same
// conditioning vector; at batch 1 each is a small gemv dominated by its call overhead.
//
// Inference keeps one packed copy [sum out_i, in] of the weights. It is rebuilt whenever any
// layer's weight or bias has changed storage or version (an optimizer step, an EMA update and a
// checkpoint load all write the parameters in place, which bumps their version counters). Under
// autograd the weights are concatenated on each call, so gradients reach every layer. A single
// row runs as a gemv (addmv): OpenBLAS's 1-row sgemm reads the weights several times slower.
// Inference may run on several threads at once (the switch-time chains side by side): the check
// and the rebuild of the packed copy hold a mutex, and each call uses its own handle of it.
// With set_weights(bf16), inference on up to kSkinnyMaxColumns rows streams the packed copy's
// bfloat16 copy (bf16_weights.h) through skinny_gemm_bf16: half the bytes of the gemv.
#pragma once

#include <torch/torch.h>

#include <cstdint>
#include <memory>
#include <mutex>
#include <vector>

#include "hcp/models/conv_impl.h"

namespace hcp::models {

class PackedLinear {
 public:
  /// Appends a layer; its outputs follow the previous layers' in forward()'s result.
  void add(const torch::nn::Linear& layer);
  /// x [B, in] -> [B, sum of out_features], layer i at columns offset(i) .. offset(i) + out_i.
  torch::Tensor forward(const torch::Tensor& x);
  std::int64_t offset(std::size_t layer) const { return offsets_.at(layer); }
  std::size_t size() const { return layers_.size(); }
  void set_weights(WeightPrecision weights) { weights_ = weights; }

 private:
  struct Stamp {
    const void* data;
    std::int64_t version;
    bool operator==(const Stamp& o) const { return data == o.data && version == o.version; }
  };
  /// The packed copy matches every layer's storage and version, on x's device (no allocation:
  /// this runs on every inference call).
  bool packed_is_current(const torch::Tensor& x) const;

  WeightPrecision weights_ = WeightPrecision::fp32;
  std::vector<torch::nn::Linear> layers_;
  std::vector<std::int64_t> offsets_;
  torch::Tensor weight_, bias_;  // the packed copy, inference only
  std::vector<Stamp> packed_stamps_;
  std::shared_ptr<std::mutex> mutex_ = std::make_shared<std::mutex>();  // guards the three above
};

}  // namespace hcp::models
