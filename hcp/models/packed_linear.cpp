#include "hcp/models/packed_linear.h"

#include "hcp/core/error.h"
#include "hcp/models/bf16_weights.h"

namespace hcp::models {

void PackedLinear::add(const torch::nn::Linear& layer) {
  HCP_CHECK(layers_.empty() || layer->weight.size(1) == layers_.front()->weight.size(1),
            "PackedLinear: every layer must read the same input width");
  offsets_.push_back(layers_.empty() ? 0 : offsets_.back() + layers_.back()->weight.size(0));
  layers_.push_back(layer);
  packed_stamps_.clear();
}

bool PackedLinear::packed_is_current(const torch::Tensor& x) const {
  if (packed_stamps_.size() != 2 * layers_.size() || weight_.device() != x.device()) return false;
  std::size_t i = 0;
  for (const auto& l : layers_) {
    for (const torch::Tensor* p : {&l->weight, &l->bias}) {
      if (!(packed_stamps_[i++] == Stamp{p->data_ptr(), static_cast<std::int64_t>(p->_version())}))
        return false;
    }
  }
  return true;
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
  torch::Tensor weight, bias;
  {
    std::lock_guard<std::mutex> lock(*mutex_);
    if (!packed_is_current(x)) {
      torch::NoGradGuard no_grad;
      packed_stamps_.clear();
      for (const auto& l : layers_) {
        weights.push_back(l->weight);
        biases.push_back(l->bias);
        packed_stamps_.push_back(
            {l->weight.data_ptr(), static_cast<std::int64_t>(l->weight._version())});
        packed_stamps_.push_back(
            {l->bias.data_ptr(), static_cast<std::int64_t>(l->bias._version())});
      }
      weight_ = torch::cat(weights);  // [sum out, in]
      bias_ = torch::cat(biases);
    }
    weight = weight_;
    bias = bias_;
  }
  return packed_product(x, weight, bias, weights_);
}

}  // namespace hcp::models
