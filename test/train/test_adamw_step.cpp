// The training step's per-parameter work on several threads (adamw_step.h, ema.h, gradient
// shards' reduction): the bits of the one-thread computation, whatever the cut.
#include <torch/torch.h>

#include <catch2/catch.hpp>
#include <vector>

#include "hcp/core/worker_pool.h"
#include "hcp/models/ema.h"
#include "hcp/train/adamw_step.h"

namespace adamw_step_test {

// Parameters of assorted sizes (the cut falls between them), each with a gradient.
std::vector<torch::Tensor> parameters(std::uint64_t seed) {
  torch::manual_seed(seed);
  std::vector<torch::Tensor> ps;
  for (const std::int64_t n : {7, 300, 1, 4096, 33, 250}) {
    ps.push_back(torch::randn({n}).requires_grad_(true));
  }
  return ps;
}

void set_gradients(const std::vector<torch::Tensor>& ps, int step) {
  torch::manual_seed(100 + step);
  for (const auto& p : ps) p.mutable_grad() = torch::randn_like(p);
}

TEST_CASE("adamw_step gives AdamW::step's bits, on one thread and on three", "[train]") {
  for (const bool amsgrad : {false, true}) {
    INFO("amsgrad " << amsgrad);
    const auto options = torch::optim::AdamWOptions(1e-2)
                             .betas({0.95, 0.999})
                             .eps(1e-8)
                             .weight_decay(1e-2)
                             .amsgrad(amsgrad);
    std::vector<torch::Tensor> stock = parameters(1), serial = parameters(1), side = parameters(1);
    torch::optim::AdamW a(stock, options), b(serial, options), c(side, options);
    hcp::WorkerPool pool(3);
    for (int step = 0; step < 5; ++step) {
      for (auto* ps : {&stock, &serial, &side}) set_gradients(*ps, step);
      if (step == 3) {  // a parameter without a gradient is skipped, as AdamW skips it
        for (auto* ps : {&stock, &serial, &side}) (*ps)[2].mutable_grad().reset();
      }
      for (auto& group : b.param_groups()) group.options().set_lr(1e-2 / (step + 1));
      for (auto& group : a.param_groups()) group.options().set_lr(1e-2 / (step + 1));
      for (auto& group : c.param_groups()) group.options().set_lr(1e-2 / (step + 1));
      a.step();
      hcp::train::adamw_step(b, nullptr);
      hcp::train::adamw_step(c, &pool);
    }
    for (std::size_t i = 0; i < stock.size(); ++i) {
      CHECK(torch::equal(stock[i], serial[i]));
      CHECK(torch::equal(stock[i], side[i]));
    }
  }
}

TEST_CASE("the EMA update on several threads, and from pairs matched once, gives the same bits",
          "[train]") {
  torch::nn::Sequential model(torch::nn::Linear(40, 30), torch::nn::Linear(30, 5));
  torch::nn::Sequential one(torch::nn::Linear(40, 30), torch::nn::Linear(30, 5));
  torch::nn::Sequential two(torch::nn::Linear(40, 30), torch::nn::Linear(30, 5));
  hcp::models::copy_module_state(*two, *one);
  hcp::WorkerPool pool(2);
  hcp::models::ema_update(*one, *model, 0.9);
  hcp::models::ema_update(*two, *model, 0.9, &pool);
  const auto a = one->parameters(), b = two->parameters();
  for (std::size_t i = 0; i < a.size(); ++i) CHECK(torch::equal(a[i], b[i]));
  CHECK_FALSE(torch::equal(a[0], model->parameters()[0]));
  // Matched once (ModulePairs): the same bits as ema_update and copy_module_state, every step.
  torch::nn::Sequential three(torch::nn::Linear(40, 30), torch::nn::Linear(30, 5));
  hcp::models::copy_module_state(*three, *one);
  const hcp::models::ModulePairs pairs(*three, *model);
  for (int step = 0; step < 3; ++step) {
    for (auto& p : model->parameters()) p.data().add_(0.25);
    hcp::models::ema_update(*one, *model, 0.8);
    pairs.ema_update(0.8, step == 1 ? &pool : nullptr);
  }
  const auto c = three->parameters();
  for (std::size_t i = 0; i < a.size(); ++i) CHECK(torch::equal(a[i], c[i]));
  pairs.copy();
  for (std::size_t i = 0; i < c.size(); ++i) CHECK(torch::equal(c[i], model->parameters()[i]));
  // The layout is checked when the pairs are made.
  torch::nn::Sequential other(torch::nn::Linear(40, 31), torch::nn::Linear(31, 5));
  CHECK_THROWS_WITH(hcp::models::ModulePairs(*other, *model), Catch::Contains("has shape"));
}

TEST_CASE("balanced_ranges cuts items into contiguous ranges of about equal size", "[train]") {
  using Ranges = std::vector<std::pair<std::size_t, std::size_t>>;
  CHECK(hcp::balanced_ranges({}, 2).empty());
  CHECK(hcp::balanced_ranges({5}, 3) == Ranges{{0, 1}});
  CHECK(hcp::balanced_ranges({1, 1, 1, 1}, 2) == Ranges{{0, 2}, {2, 4}});
  CHECK(hcp::balanced_ranges({100, 1, 1, 1}, 2) == Ranges{{0, 1}, {1, 4}});
  CHECK(hcp::balanced_ranges({1, 1, 1, 100}, 3) == Ranges{{0, 2}, {2, 3}, {3, 4}});
  CHECK(hcp::balanced_ranges({3, 3, 3}, 1) == Ranges{{0, 3}});
}

}  // namespace adamw_step_test
