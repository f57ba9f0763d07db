#include "hcp/models/ema.h"

#include <torch/torch.h>

#include <sstream>
#include <string>
#include <vector>

#include "hcp/core/error.h"
#include "hcp/core/worker_pool.h"

namespace hcp::models {

// Every tensor of `target` with its namesake of `source`: the parameters, then the buffers.
struct EmaPair {
  torch::Tensor target, source;
  bool parameter;
};

namespace {

using NamedTensors = torch::OrderedDict<std::string, torch::Tensor>;

std::string shape_text(const torch::Tensor& t) {
  if (!t.defined()) return "undefined";
  std::ostringstream out;
  out << t.sizes();
  return out.str();
}

// Every name in `model` exists in `ema` with the same shape, and vice versa; `what` is
// "parameter" or "buffer". Checked before anything is written, so that a mismatch leaves the EMA
// copy untouched.
void check_same_layout(const NamedTensors& ema, const NamedTensors& model, const char* what) {
  for (const auto& item : model) {
    const torch::Tensor* e = ema.find(item.key());
    if (e == nullptr) {
      throw Error(std::string("EMA update: ") + what + " '" + item.key() +
                  "' of the model is missing from the EMA copy");
    }
    if (e->defined() != item.value().defined() ||
        (e->defined() && e->sizes() != item.value().sizes())) {
      throw Error(std::string("EMA update: ") + what + " '" + item.key() + "' has shape " +
                  shape_text(*e) + " in the EMA copy but " + shape_text(item.value()) +
                  " in the model");
    }
  }
  for (const auto& item : ema) {
    if (model.find(item.key()) == nullptr) {
      throw Error(std::string("EMA update: ") + what + " '" + item.key() +
                  "' of the EMA copy is missing from the model");
    }
  }
}

std::vector<EmaPair> match(torch::nn::Module& target, const torch::nn::Module& source) {
  const NamedTensors source_params = source.named_parameters(/*recurse=*/true);
  const NamedTensors target_params = target.named_parameters(/*recurse=*/true);
  const NamedTensors source_buffers = source.named_buffers(/*recurse=*/true);
  const NamedTensors target_buffers = target.named_buffers(/*recurse=*/true);
  check_same_layout(target_params, source_params, "parameter");
  check_same_layout(target_buffers, source_buffers, "buffer");
  std::vector<EmaPair> pairs;
  for (const auto& item : source_params) {
    if (item.value().defined())
      pairs.push_back({*target_params.find(item.key()), item.value(), true});
  }
  for (const auto& item : source_buffers) {
    if (item.value().defined())
      pairs.push_back({*target_buffers.find(item.key()), item.value(), false});
  }
  return pairs;
}

// DP EMAModel.step: frozen parameters (and BatchNorm's) are copied, trainable ones are averaged as
// ema.mul_(decay).add_(p, alpha = 1 - decay); buffers are copied. With copy_all, everything is
// copied. Each pair touches only its own two tensors, so a pool's cut gives the same bits.
void blend(const std::vector<EmaPair>& pairs, double decay, bool copy_all, WorkerPool* pool) {
  auto apply = [&](std::size_t begin, std::size_t end) {
    torch::NoGradGuard no_grad;  // grad mode is per thread
    for (std::size_t i = begin; i < end; ++i) {
      torch::Tensor e = pairs[i].target;
      const torch::Tensor source = pairs[i].source.to(e.options());
      if (pairs[i].parameter && pairs[i].source.requires_grad() && !copy_all) {
        e.mul_(decay).add_(source, 1.0 - decay);
      } else {
        e.copy_(source);
      }
    }
  };
  std::vector<std::int64_t> sizes;
  for (const EmaPair& p : pairs) sizes.push_back(p.source.numel());
  for_balanced_ranges(pool, sizes, apply);
}

}  // namespace

void ema_update(torch::nn::Module& ema, const torch::nn::Module& model, double decay,
                WorkerPool* pool) {
  blend(match(ema, model), decay, /*copy_all=*/false, pool);
}

void copy_module_state(torch::nn::Module& target, const torch::nn::Module& source) {
  blend(match(target, source), 0.0, /*copy_all=*/true, nullptr);
}

struct ModulePairs::Impl {
  std::vector<EmaPair> pairs;
};

ModulePairs::ModulePairs(torch::nn::Module& target, const torch::nn::Module& source)
    : impl_(std::make_unique<Impl>(Impl{match(target, source)})) {}
ModulePairs::~ModulePairs() = default;
ModulePairs::ModulePairs(ModulePairs&&) noexcept = default;
ModulePairs& ModulePairs::operator=(ModulePairs&&) noexcept = default;

void ModulePairs::ema_update(double decay, WorkerPool* pool) const {
  blend(impl_->pairs, decay, /*copy_all=*/false, pool);
}

void ModulePairs::copy(WorkerPool* pool) const {
  blend(impl_->pairs, 0.0, /*copy_all=*/true, pool);
}

}  // namespace hcp::models
