#include "hcp/train/adamw_step.h"

#include <torch/torch.h>

#include <cmath>
#include <string>
#include <vector>

#include "hcp/core/error.h"

namespace hcp::train {
namespace {

struct Update {
  torch::Tensor param;
  const torch::optim::AdamWOptions* options = nullptr;
  torch::optim::AdamWParamState* state = nullptr;
};

// The update of one parameter, as AdamW::step does it.
void update(const Update& u) {
  torch::Tensor p = u.param;  // a handle: the updates below are in place
  const torch::Tensor& grad = p.grad();
  const torch::optim::AdamWOptions& o = *u.options;
  torch::optim::AdamWParamState& state = *u.state;
  if (o.weight_decay() != 0) p.mul_(1 - o.lr() * o.weight_decay());  // decoupled weight decay
  state.step(state.step() + 1);
  const double beta1 = std::get<0>(o.betas()), beta2 = std::get<1>(o.betas());
  const double bias_correction1 = 1 - std::pow(beta1, state.step());
  const double bias_correction2 = 1 - std::pow(beta2, state.step());
  state.exp_avg().mul_(beta1).add_(grad, 1 - beta1);
  state.exp_avg_sq().mul_(beta2).addcmul_(grad, grad, 1 - beta2);
  torch::Tensor denom;
  if (o.amsgrad()) {
    torch::max_out(state.max_exp_avg_sq(), state.exp_avg_sq(), state.max_exp_avg_sq());
    denom = (state.max_exp_avg_sq().sqrt() / std::sqrt(bias_correction2)).add_(o.eps());
  } else {
    denom = (state.exp_avg_sq().sqrt() / std::sqrt(bias_correction2)).add_(o.eps());
  }
  p.addcdiv_(state.exp_avg(), denom, -(o.lr() / bias_correction1));
}

}  // namespace

void adamw_step(torch::optim::AdamW& optimizer, WorkerPool* pool) {
  torch::NoGradGuard no_grad;
  // In order and on this thread: the list of updates, and the state of a parameter's first step
  // (the map is only read once the updates run side by side).
  std::vector<Update> updates;
  std::vector<std::int64_t> sizes;
  auto& states = optimizer.state();
  for (auto& group : optimizer.param_groups()) {
    const auto& options = static_cast<const torch::optim::AdamWOptions&>(group.options());
    for (auto& p : group.params()) {
      if (!p.grad().defined()) continue;
      HCP_CHECK(!p.grad().is_sparse(), "AdamW: sparse gradients are not supported");
      const std::string key = c10::guts::to_string(p.unsafeGetTensorImpl());
      auto found = states.find(key);
      if (found == states.end()) {
        auto state = std::make_unique<torch::optim::AdamWParamState>();
        state->step(0);
        state->exp_avg(torch::zeros_like(p, torch::MemoryFormat::Preserve));
        state->exp_avg_sq(torch::zeros_like(p, torch::MemoryFormat::Preserve));
        if (options.amsgrad()) {
          state->max_exp_avg_sq(torch::zeros_like(p, torch::MemoryFormat::Preserve));
        }
        found = states.emplace(key, std::move(state)).first;
      }
      updates.push_back(
          {p, &options, static_cast<torch::optim::AdamWParamState*>(found->second.get())});
      sizes.push_back(p.numel());
    }
  }
  for_balanced_ranges(pool, sizes, [&](std::size_t begin, std::size_t end) {
    torch::NoGradGuard worker_no_grad;  // grad mode is per thread
    for (std::size_t i = begin; i < end; ++i) update(updates[i]);
  });
}

}  // namespace hcp::train
