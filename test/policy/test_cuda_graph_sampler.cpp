// The contract a CUDA graph of the sampler loop relies on, checked on the CPU: the loop asks for
// exactly the plan's noise draws, in order, and a loop fed from a pre-drawn buffer (the graph's
// input path) gives sample()'s actions bit for bit. The replay itself needs a GPU:
// test_sampler_cuda.cpp.
#include <torch/torch.h>

#include <catch2/catch.hpp>

#include "hcp/core/error.h"
#include "hcp/policy/cuda_graph_sampler.h"
#include "hcp/policy/hybrid_policy.h"
#include "hcp/policy/samplers/ddim.h"
#include "test/support/sampler_fixture.h"

using namespace hcp;

namespace {

// Every sampler type, with settings that give it teacher steps, a jump and chain times.
std::vector<policy::SamplerSettings> graph_cases(const test::SamplerFixture& f) {
  auto ddim = f.sampler("ddim", 5);
  ddim.sections.set("ddim", policy::DdimOptions{0.5});
  return {f.sampler("ddpm"),
          ddim,
          f.sampler("hcp", 0, 5),
          f.sampler("consistency"),
          f.chain_sampler(5, {6, 2}),
          f.sampler("hcp_ode", 0, 5),
          f.sampler("hcp_denoise", 0, 5)};
}

}  // namespace

TEST_CASE("the sampler loop asks for the plan's noise draws, in order, once each",
          "[policy][sampler][cuda_graph]") {
  const test::SamplerFixture f;
  const torch::Tensor cond = f.teacher_cond();
  for (const policy::SamplerSettings& s : graph_cases(f)) {
    INFO(s.type);
    const auto sampler = policy::sampler_registry().create(f.models, s);
    policy::SamplerConditioning c;
    c.teacher = cond;
    if (sampler->nfe().student > 0) {
      policy::ConsistencyModel student = f.models.student;
      torch::NoGradGuard no_grad;
      c.student = student->encode(policy::prepare_obs(f.obs, f.models.teacher->shape(),
                                                      f.models.policy, f.normalizer, torch::kCPU));
    }
    std::vector<std::int64_t> asked;
    const torch::Tensor x0 = sampler->run(c, 5, [&](std::int64_t k) {
      asked.push_back(k);
      return torch::randn(sampler->noise_shape(5));
    });
    std::vector<std::int64_t> expected(static_cast<size_t>(sampler->plan().noise_draws()));
    for (size_t k = 0; k < expected.size(); ++k) expected[k] = static_cast<std::int64_t>(k);
    CHECK(asked == expected);
    CHECK(x0.sizes() == std::vector<std::int64_t>{5, 8, 1});
  }
}

TEST_CASE("a loop fed from pre-drawn noise, as a CUDA graph is, gives sample()'s actions",
          "[policy][sampler][cuda_graph]") {
  const test::SamplerFixture f;
  torch::NoGradGuard no_grad;
  const policy::ObsBatch normalized = policy::prepare_obs(
      f.obs, f.models.teacher->shape(), f.models.policy, f.normalizer, torch::kCPU);
  policy::DiffusionModel teacher = f.models.teacher;
  policy::ConsistencyModel student = f.models.student;
  const policy::SamplerConditioning c{teacher->encode(normalized), student->encode(normalized)};
  for (const policy::SamplerSettings& s : graph_cases(f)) {
    INFO(s.type);
    const auto sampler = policy::sampler_registry().create(f.models, s);
    at::Generator eager_gen = policy::make_generator(5);
    const torch::Tensor eager = sampler->sample(c, 5, eager_gen);
    // The graph's path: every draw first, into one [draws, B, T, Da] buffer, then slices of it.
    at::Generator buffer_gen = policy::make_generator(5);
    std::vector<torch::Tensor> draws;
    for (std::int64_t k = 0; k < sampler->plan().noise_draws(); ++k) {
      draws.push_back(policy::cpu_randn(sampler->noise_shape(5), buffer_gen, torch::kCPU));
    }
    const torch::Tensor buffer = torch::stack(draws);
    const torch::Tensor replayed = sampler->run(c, 5, [&](std::int64_t k) { return buffer[k]; });
    CHECK(torch::equal(replayed, eager));
  }
}

TEST_CASE("runtime.cuda_graph changes nothing on the CPU, and a graph needs a CUDA device",
          "[policy][sampler][cuda_graph]") {
  const test::SamplerFixture f;
  const policy::SamplerSettings s = f.sampler("hcp", 0, 5);
  policy::HybridPolicy p(f.models, f.normalizer, s);
  p.set_cuda_graph(true);
  CHECK_FALSE(p.uses_cuda_graph());
  at::Generator g = policy::make_generator(8);
  CHECK(torch::equal(p.predict_action(f.obs, g).action, f.run(s, 8).action));

  const auto sampler = policy::sampler_registry().create(f.models, s);
  try {
    policy::CudaGraphSampler graph(*sampler);
    FAIL("a CUDA graph of a CPU sampler was built");
  } catch (const Error& e) {
    const std::string what = e.what();
    INFO(what);
    CHECK(what.find(policy::CudaGraphSampler::available() ? "CUDA device" : "without CUDA") !=
          std::string::npos);
  }
}
