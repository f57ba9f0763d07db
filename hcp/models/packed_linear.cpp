#include "hcp/models/packed_linear.h"

#include "hcp/core/error.h"

namespace hcp::models {

void PackedLinear::add(const torch::nn::Linear& layer) {
  HCP_CHECK(layers_.empty() || layer->weight.size(1) == layers_.front()->weight.size(1),
            "PackedLinear: every layer must read the same input width");
  offsets_.push_back(layers_.empty() ? 0 : offsets_.back() + layers_.back()->weight.size(0));
  layers_.push_back(layer);
  packed_stamps_.clear();
}

std::vector<PackedLinear::Stamp> PackedLinear::stamps() const {
  std::vector<Stamp> out;
  out.reserve(2 * layers_.size());
  for (const auto& l : layers_) {
    out.push_back({l->weight.data_ptr(), static_cast<std::int64_t>(l->weight._version())});
    out.push_back({l->bias.data_ptr(), static_cast<std::int64_t>(l->bias._version())});
  }
  return out;
}

torch::Tensor PackedLinear::forward(const torch::Tensor& x) {
  HCP_CHECK(!layers_.empty(), "PackedLinear: no layers");
  std::vector<torch::Tensor> weights, biases;
  const bool autograd = torch::GradMode::is_enabled() &&
                        (x.requires_grad() || layers_.front()->weight.requires_grad());
  if (autograd) {
    for (const auto& l : layers_) {
      weights.push_back(l->weight);
      biases.push_back(l->bias);
    }
    return torch::addmm(torch::cat(biases), x, torch::cat(weights).t());
  }
  std::vector<Stamp> now = stamps();
  if (now != packed_stamps_ || weight_.device() != x.device()) {
    torch::NoGradGuard no_grad;
    for (const auto& l : layers_) {
      weights.push_back(l->weight);
      biases.push_back(l->bias);
    }
    weight_ = torch::cat(weights);  // [sum out, in]
    bias_ = torch::cat(biases);
    packed_stamps_ = std::move(now);
  }
  // One row: a gemv, which OpenBLAS runs ~6x faster than the equivalent 1-row sgemm.
  if (x.size(0) == 1) return torch::addmv(bias_, weight_, x[0]).unsqueeze(0);
  return torch::addmm(bias_, x, weight_.t());
}

}  // namespace hcp::models
