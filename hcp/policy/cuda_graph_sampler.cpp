// See cuda_graph_sampler.h. Compiled without the shared PCH: HCP_WITH_CUDA (set by CMake for a
// LibTorch with CUDA) pulls in ATen's CUDA headers.
#include "hcp/policy/cuda_graph_sampler.h"

#include <torch/torch.h>

#include <sstream>
#include <vector>

#include "hcp/core/error.h"

#ifdef HCP_WITH_CUDA
#include <ATen/cuda/CUDAGraph.h>
#include <c10/cuda/CUDAGuard.h>
#include <c10/cuda/CUDAStream.h>
#endif

namespace hcp::policy {

#ifdef HCP_WITH_CUDA

struct CudaGraphSampler::Graph {
  at::cuda::CUDAGraph graph;
  torch::Tensor noise_host;  ///< [draws, B, T, Da] pinned: this call's draws, in plan order
  torch::Tensor noise;       ///< the same on the device, read by the graph
  SamplerConditioning cond;  ///< the graph's conditioning inputs (undefined where unused)
  torch::Tensor output;      ///< x0 [B, T, Da], rewritten by every replay
};

bool CudaGraphSampler::available() { return true; }

CudaGraphSampler::CudaGraphSampler(const Sampler& sampler) : sampler_(sampler) {
  if (!sampler_.models().device.is_cuda()) {
    throw Error("a CUDA graph needs the sampler's networks on a CUDA device, not " +
                sampler_.models().device.str());
  }
}

namespace {

std::string shape_text(const torch::Tensor& t) {
  if (!t.defined()) return "none";
  std::ostringstream out;
  out << t.sizes();
  return out.str();
}

// A static input buffer holding a copy of `given` (undefined stays undefined).
torch::Tensor static_copy(const torch::Tensor& given, c10::Device device) {
  return given.defined() ? given.to(device).clone() : torch::Tensor();
}

void check_same_shape(const torch::Tensor& captured, const torch::Tensor& given, const char* which,
                      std::int64_t batch) {
  if (captured.defined() != given.defined() ||
      (captured.defined() && captured.sizes() != given.sizes())) {
    throw Error(std::string("CUDA graph of batch ") + std::to_string(batch) + ": the " + which +
                " conditioning is " + shape_text(given) + ", the graph was captured with " +
                shape_text(captured));
  }
}

}  // namespace

CudaGraphSampler::Graph& CudaGraphSampler::graph_for(const SamplerConditioning& cond,
                                                     std::int64_t batch) {
  if (const auto it = graphs_.find(batch); it != graphs_.end()) {
    check_same_shape(it->second->cond.teacher, cond.teacher, "teacher", batch);
    check_same_shape(it->second->cond.student, cond.student, "student", batch);
    return *it->second;
  }
  const c10::Device given = sampler_.models().device;  // "cuda" alone is the current device
  const c10::Device device =
      given.has_index() ? given : c10::Device(c10::kCUDA, c10::cuda::current_device());
  auto g = std::make_unique<Graph>();
  std::vector<std::int64_t> sizes{sampler_.plan().noise_draws()};
  const std::vector<std::int64_t> draw = sampler_.noise_shape(batch);
  sizes.insert(sizes.end(), draw.begin(), draw.end());
  g->noise_host =
      torch::empty(sizes, torch::TensorOptions().dtype(torch::kFloat32).pinned_memory(true));
  g->noise = torch::zeros(sizes, torch::TensorOptions().dtype(torch::kFloat32).device(device));
  g->cond.teacher = static_copy(cond.teacher, device);
  g->cond.student = static_copy(cond.student, device);
  Graph& graph = *g;
  const Sampler::NoiseSource from_buffer = [&graph](std::int64_t k) { return graph.noise[k]; };

  torch::NoGradGuard no_grad;
  const c10::cuda::CUDAGuard on_device(device);
  torch::cuda::synchronize();  // the buffers above are filled before the side stream reads them
  try {
    // Captures run on a stream of their own. The warm-up calls build, outside the capture, what
    // the networks make on first use (the step embedding's frequency table on the device,
    // cuBLAS and cuDNN workspaces).
    const c10::cuda::CUDAStreamGuard on_side(c10::cuda::getStreamFromPool(false, device.index()));
    for (int i = 0; i < 3; ++i) sampler_.run(graph.cond, batch, from_buffer);
    c10::cuda::getCurrentCUDAStream().synchronize();
    graph.graph.capture_begin();
    try {
      graph.output = sampler_.run(graph.cond, batch, from_buffer);
    } catch (...) {
      try {
        graph.graph.capture_end();  // ends the stream's capture so the device stays usable
      } catch (...) {
      }
      throw;
    }
    graph.graph.capture_end();
    c10::cuda::getCurrentCUDAStream().synchronize();
  } catch (const c10::Error& e) {
    throw Error(
        "capturing the sampler loop as a CUDA graph (batch " + std::to_string(batch) +
        ") failed; runtime.cuda_graph=false runs it eagerly: " + e.what_without_backtrace());
  }
  return *graphs_.emplace(batch, std::move(g)).first->second;
}

torch::Tensor CudaGraphSampler::sample(const SamplerConditioning& cond, std::int64_t batch,
                                       at::Generator& generator) {
  torch::NoGradGuard no_grad;
  Graph& g = graph_for(cond, batch);
  // The plan's draws from the CPU generator, in Sampler::sample's order and shapes.
  const std::vector<std::int64_t> shape = sampler_.noise_shape(batch);
  for (std::int64_t k = 0; k < g.noise_host.size(0); ++k) {
    g.noise_host[k].copy_(cpu_randn(shape, generator, torch::kCPU));
  }
  // Blocking copies on the stream the graph replays on: the last replay has read its inputs
  // before they are overwritten, and this replay reads the new ones.
  g.noise.copy_(g.noise_host);
  if (g.cond.teacher.defined()) g.cond.teacher.copy_(cond.teacher);
  if (g.cond.student.defined()) g.cond.student.copy_(cond.student);
  g.graph.replay();
  return g.output.clone();
}

#else  // a LibTorch without CUDA

struct CudaGraphSampler::Graph {};

bool CudaGraphSampler::available() { return false; }

CudaGraphSampler::CudaGraphSampler(const Sampler& sampler) : sampler_(sampler) {
  throw Error(
      "runtime.cuda_graph: this hcp was built against a LibTorch without CUDA (build against a "
      "CUDA LibTorch, docs/benchmarks.md \"GPU\", or set runtime.cuda_graph=false)");
}

CudaGraphSampler::Graph& CudaGraphSampler::graph_for(const SamplerConditioning&, std::int64_t) {
  throw Error("CUDA graphs need a LibTorch with CUDA");
}

torch::Tensor CudaGraphSampler::sample(const SamplerConditioning& cond, std::int64_t batch,
                                       at::Generator&) {
  graph_for(cond, batch);
  return {};
}

#endif

CudaGraphSampler::~CudaGraphSampler() = default;

}  // namespace hcp::policy
