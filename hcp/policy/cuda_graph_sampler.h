// A sampler's whole loop replayed as one CUDA graph (docs/benchmarks.md, "GPU"): at batch 1 a
// step of the DP UNet is a few hundred small kernels, and launching them one by one from the
// host costs more than running them. The first call at a batch size captures Sampler::run into
// a graph whose inputs are static device buffers: the conditioning [B, G] of each network and
// every noise draw of the plan, [noise_draws, B, T, Da]. Each call then draws the plan's noise
// from the caller's CPU generator in the same order and shapes as Sampler::sample does (so a
// graph, the eager loop and the CPU give the same actions for a seed), copies it and the
// conditioning into those buffers, replays the graph and returns a copy of its output.
//
// Built only against a LibTorch with CUDA (HCP_WITH_CUDA); elsewhere available() is false and
// the constructor throws. runtime.cuda_graph turns it on for `hcp run`, `hcp eval` and
// `hcp bench` (which times eager and graph side by side).
#pragma once

#include <cstdint>
#include <map>
#include <memory>

#include "hcp/policy/sampler.h"

namespace hcp::policy {

class CudaGraphSampler {
 public:
  /// Whether this build can capture CUDA graphs (LibTorch with CUDA).
  static bool available();

  /// `sampler` must outlive this and run on a CUDA device; hcp::Error otherwise (naming why:
  /// a CPU device, or a build without CUDA).
  explicit CudaGraphSampler(const Sampler& sampler);
  ~CudaGraphSampler();
  CudaGraphSampler(const CudaGraphSampler&) = delete;
  CudaGraphSampler& operator=(const CudaGraphSampler&) = delete;

  /// Sampler::sample's result for the same arguments, from the graph of this batch size
  /// (captured on the first call at that size; conditioning of another shape than the captured
  /// one is an hcp::Error). No autograd.
  torch::Tensor sample(const SamplerConditioning& cond, std::int64_t batch,
                       at::Generator& generator);

  /// Batch sizes captured so far.
  std::int64_t graphs() const { return static_cast<std::int64_t>(graphs_.size()); }

 private:
  struct Graph;  // the captured graph and its static buffers (cuda_graph_sampler.cpp)
  Graph& graph_for(const SamplerConditioning& cond, std::int64_t batch);

  const Sampler& sampler_;
  std::map<std::int64_t, std::unique_ptr<Graph>> graphs_;
};

}  // namespace hcp::policy
