// The samplers on a CUDA device (skipped, exit 77, where there is none; CI has none): the eager
// loop and its CUDA-graph replay give the CPU's actions for a seed, at batch 1 and 8, because all
// noise is drawn on the CPU in the plan's order. TF32 is off here: with it, cuDNN's convolutions
// round to 10-bit mantissas and 20 steps drift past the 1e-4 this checks.
#include <torch/torch.h>

#include <catch2/catch.hpp>

#include "hcp/policy/cuda_graph_sampler.h"
#include "hcp/policy/hybrid_policy.h"
#include "hcp/policy/samplers/ddim.h"
#include "test/support/sampler_fixture.h"
#include "test/support/skip.h"
#include "test/support/tensor_checks.h"

using namespace hcp;

namespace {

struct CudaCase {
  policy::SamplerSettings sampler;
  std::string name;
};

std::vector<CudaCase> cuda_cases(const test::SamplerFixture& f) {
  auto ddim = f.sampler("ddim", 5);
  ddim.sections.set("ddim", policy::DdimOptions{0.5});
  return {{f.sampler("ddpm"), "ddpm"},
          {ddim, "ddim"},
          {f.sampler("hcp", 0, 5), "hcp 5+1"},
          {f.sampler("consistency"), "consistency"},
          {f.chain_sampler(5, {6, 2}), "hcp_chain"}};
}

policy::ObsBatch obs_of_batch(std::int64_t batch, std::uint64_t seed) {
  at::Generator g = policy::make_generator(seed);
  return {{"state", torch::randn({batch, 2, 1}, g)}};
}

torch::Tensor actions(policy::HybridPolicy& p, const policy::ObsBatch& obs, std::uint64_t seed) {
  at::Generator g = policy::make_generator(seed);
  return p.predict_action(obs, g).action_pred.cpu();
}

void full_precision_on_cuda() {
  at::globalContext().setAllowTF32CuDNN(false);
  at::globalContext().setAllowTF32CuBLAS(false);
}

}  // namespace

TEST_CASE("on CUDA the eager loop and its CUDA graph give the CPU's actions",
          "[policy][sampler][cuda]") {
  if (!torch::cuda::is_available()) HCP_SKIP("no CUDA device here (LibTorch or machine)");
  full_precision_on_cuda();
  const test::SamplerFixture f;
  policy::SamplerModels on_cuda = f.models;
  test::SamplerFixture copy;  // the same weights (seeded), moved to the GPU by HybridPolicy
  on_cuda.teacher = copy.models.teacher;
  on_cuda.student = copy.models.student;
  on_cuda.device = torch::Device(torch::kCUDA, 0);
  for (const CudaCase& c : cuda_cases(f)) {
    policy::HybridPolicy cpu(f.models, f.normalizer, c.sampler);
    policy::HybridPolicy eager(on_cuda, f.normalizer, c.sampler);
    policy::HybridPolicy graph(on_cuda, f.normalizer, c.sampler);
    graph.set_cuda_graph(true);
    REQUIRE(graph.uses_cuda_graph());
    for (const std::int64_t batch : {1, 8}) {
      INFO(c.name << ", batch " << batch);
      const policy::ObsBatch obs = obs_of_batch(batch, 40 + static_cast<std::uint64_t>(batch));
      const torch::Tensor reference = actions(cpu, obs, 3);
      CHECK(test::max_abs_diff(actions(eager, obs, 3), reference) < 1e-4);
      CHECK(test::max_abs_diff(actions(graph, obs, 3), reference) < 1e-4);  // captures
      CHECK(test::max_abs_diff(actions(graph, obs, 3), reference) < 1e-4);  // replays
      // A replay reads this call's noise and observations, not the captured ones.
      CHECK(test::max_abs_diff(actions(graph, obs, 4), actions(cpu, obs, 4)) < 1e-4);
      const policy::ObsBatch other = obs_of_batch(batch, 90);
      CHECK(test::max_abs_diff(actions(graph, other, 3), actions(cpu, other, 3)) < 1e-4);
      CHECK(test::max_abs_diff(actions(graph, other, 3), reference) > 1e-4);
    }
  }
}

TEST_CASE("a CUDA graph refuses conditioning of another shape than it captured",
          "[policy][sampler][cuda]") {
  if (!torch::cuda::is_available()) HCP_SKIP("no CUDA device here (LibTorch or machine)");
  const test::SamplerFixture f;
  const std::int64_t G = f.teacher_cond().size(1);
  policy::SamplerModels on_cuda = f.models;  // the fixture's networks move to the GPU
  on_cuda.device = torch::Device(torch::kCUDA, 0);
  policy::HybridPolicy p(on_cuda, f.normalizer, f.sampler("hcp", 0, 5));
  const auto sampler = policy::sampler_registry().create(p.models(), f.sampler("hcp", 0, 5));
  policy::CudaGraphSampler graph(*sampler);
  const auto opts = torch::TensorOptions().device(on_cuda.device);
  at::Generator g = policy::make_generator(1);
  graph.sample({torch::zeros({2, G}, opts), torch::zeros({2, G}, opts)}, 2, g);
  CHECK(graph.graphs() == 1);
  CHECK_THROWS_WITH(graph.sample({torch::zeros({2, G}, opts), torch::Tensor()}, 2, g),
                    Catch::Contains("student conditioning is none"));
}
