#include "hcp/models/ema.h"

#include <torch/torch.h>

#include <sstream>
#include <string>
#include <vector>

#include "hcp/core/error.h"
#include "hcp/core/worker_pool.h"

namespace hcp::models {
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

// DP EMAModel.step: for each parameter, frozen ones (and BatchNorm's) are copied, trainable ones
// are averaged as ema.mul_(decay).add_(p, alpha = 1 - decay). With copy_all, everything is copied.
void blend(torch::nn::Module& ema, const torch::nn::Module& model, double decay, bool copy_all,
           WorkerPool* pool) {
  torch::NoGradGuard no_grad;
  const NamedTensors model_params = model.named_parameters(/*recurse=*/true);
  const NamedTensors ema_params = ema.named_parameters(/*recurse=*/true);
  const NamedTensors model_buffers = model.named_buffers(/*recurse=*/true);
  const NamedTensors ema_buffers = ema.named_buffers(/*recurse=*/true);
  check_same_layout(ema_params, model_params, "parameter");
  check_same_layout(ema_buffers, model_buffers, "buffer");

  struct Pair {
    torch::Tensor target, source;
    bool average;
  };
  std::vector<Pair> pairs;
  std::vector<std::int64_t> sizes;
  for (const auto& item : model_params) {
    const torch::Tensor& p = item.value();
    if (!p.defined()) continue;
    pairs.push_back({*ema_params.find(item.key()), p, p.requires_grad() && !copy_all});
    sizes.push_back(p.numel());
  }
  for (const auto& item : model_buffers) {
    if (!item.value().defined()) continue;
    pairs.push_back({*ema_buffers.find(item.key()), item.value(), false});
    sizes.push_back(item.value().numel());
  }
  auto apply = [&](std::size_t begin, std::size_t end) {
    torch::NoGradGuard worker_no_grad;  // grad mode is per thread
    for (std::size_t i = begin; i < end; ++i) {
      torch::Tensor& e = pairs[i].target;
      const torch::Tensor source = pairs[i].source.to(e.options());
      if (pairs[i].average) {
        e.mul_(decay).add_(source, 1.0 - decay);
      } else {
        e.copy_(source);
      }
    }
  };
  if (pool == nullptr || pool->threads() <= 1) {
    apply(0, pairs.size());
    return;
  }
  // Each pair touches only its own two tensors: any cut gives the same bits.
  const auto ranges = balanced_ranges(sizes, pool->threads());
  pool->parallel_for(ranges.size(),
                     [&](std::size_t r) { apply(ranges[r].first, ranges[r].second); });
}

}  // namespace

void ema_update(torch::nn::Module& ema, const torch::nn::Module& model, double decay,
                WorkerPool* pool) {
  blend(ema, model, decay, /*copy_all=*/false, pool);
}

void copy_module_state(torch::nn::Module& target, const torch::nn::Module& source) {
  blend(target, source, 0.0, /*copy_all=*/true, nullptr);
}

}  // namespace hcp::models
