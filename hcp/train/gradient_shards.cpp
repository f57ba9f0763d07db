#include "hcp/train/gradient_shards.h"

#include <algorithm>

#include "hcp/core/error.h"

namespace hcp::train {

GradientShards::GradientShards(int shards, int threads)
    : shards_(shards),
      intra_(std::max(1, std::max(threads, 1) / std::clamp(shards, 1, std::max(threads, 1)))),
      pool_(std::clamp(shards, 1, std::max(threads, 1))) {
  HCP_CHECK(shards >= 1, "gradient shards: expected at least 1, got " << shards);
}

void GradientShards::run(const std::function<void(int shard)>& fn) {
  if (pool_.threads() == 1) {  // one thread: no change of the caller's thread count
    for (int s = 0; s < shards_; ++s) fn(s);
    return;
  }
  const int intra = intra_;
  pool_.parallel_for(static_cast<std::size_t>(shards_), [&](std::size_t s) {
    // Each thread, the caller's included, runs its shard with `intra` threads (OpenBLAS's
    // OpenMP build reads the calling thread's count); a no-op when it already has them.
    use_intra_op_threads(intra);
    fn(static_cast<int>(s));
  });
}

void GradientShards::reduce(const std::vector<std::vector<torch::Tensor>>& parameters,
                            WorkerPool* pool) {
  if (parameters.size() <= 1) return;
  const std::vector<torch::Tensor>& main = parameters[0];
  for (size_t s = 1; s < parameters.size(); ++s) {
    HCP_CHECK(parameters[s].size() == main.size(), "gradient shards: shard "
                                                       << s << " has " << parameters[s].size()
                                                       << " parameters, shard 0 " << main.size());
  }
  const double scale = 1.0 / static_cast<double>(parameters.size());
  auto sum_range = [&](std::size_t begin, std::size_t end) {
    torch::NoGradGuard no_grad;
    for (size_t i = begin; i < end; ++i) {
      torch::Tensor sum = main[i].grad();
      for (size_t s = 1; s < parameters.size(); ++s) {
        torch::Tensor& g = parameters[s][i].mutable_grad();
        if (!g.defined()) continue;
        if (!sum.defined()) {
          sum = torch::zeros_like(main[i]);
          main[i].mutable_grad() = sum;
        }
        sum.add_(g);
        g.reset();
      }
      if (sum.defined()) sum.mul_(scale);
    }
  };
  std::vector<std::int64_t> sizes;
  for (const auto& p : main) sizes.push_back(p.numel());
  for_balanced_ranges(pool, sizes, sum_range);
}

}  // namespace hcp::train
