// The consistency student: the boundary condition g(x, sigma_min) = x holds exactly, and the
// teacher initialisation makes the student the teacher's own Eq. 5 x0 estimate (shifted by
// sigma_min).
#include <catch2/catch.hpp>

#include <torch/torch.h>

#include "hcp/experiment/experiment_settings.h"
#include "hcp/policy/consistency_model.h"
#include "test/support/tensor_checks.h"
#include "test/support/toy_dataset.h"

using namespace hcp;

TEST_CASE("the consistency student keeps its boundary condition and starts as the teacher",
          "[policy][consistency]") {
  const experiment::Experiment e =
      experiment::load_experiment_text(test::tiny_teacher_yaml("unused.h5"), "toy.yaml", {});
  const policy::DiffusionPolicySettings& settings = e.settings.policy;
  const policy::PolicyShape shape{{{"state", models::ObsKeyType::LowDim, {1}}}, 1};
  torch::manual_seed(7);
  policy::DiffusionModel teacher(shape, settings);
  policy::ConsistencyModel student(shape, settings);  // random weights, not the teacher's
  torch::NoGradGuard no_grad;
  const std::int64_t B = 6;
  const torch::Tensor x = torch::randn({B, 8, 1}) * 3.0;
  const torch::Tensor obs = torch::randn({B, 2, 1});
  const auto at = [&](std::int64_t t) { return torch::full({B}, t, torch::kInt64); };

  SECTION("g(x, sigma_min) = x exactly, whatever the weights") {
    const torch::Tensor cond = student->encode({{"state", obs}});
    CHECK(torch::equal(student->forward(x, at(0), cond), x));
    CHECK(test::max_abs_diff(student->forward(x, at(1), cond), x) > 1e-3);  // not the identity elsewhere
    for (auto& p : student->parameters()) p.mul_(-7.0);
    CHECK(torch::equal(student->forward(x, at(0), student->encode({{"state", obs}})), x));
  }
  SECTION("forward_at(x, t) is forward(x, [t] * B): the samplers' host-scalar form") {
    const torch::Tensor cond = student->encode({{"state", obs}});
    CHECK(torch::equal(student->forward_at(x, 0, cond), x));
    for (const std::int64_t t : {1, 7, 19}) {
      INFO("t = " << t);
      CHECK(test::max_abs_diff(student->forward_at(x, t, cond), student->forward(x, at(t), cond)) <
            1e-6 * std::max(1.0, student->sigmas().sigma(t)));
    }
  }
  SECTION("initialised from the teacher, g = x_ve - (sigma - sigma_min) eps_teacher(alpha x_ve, t)") {
    student->init_from_teacher(teacher);
    const auto named = student->named_parameters();
    CHECK(named.size() == teacher->named_parameters().size());
    CHECK(named.find("net.unet.final_conv.1.weight") != nullptr);
    const diffusion::SigmaSchedule& sigmas = student->sigmas();
    CHECK(sigmas.size() == 20);
    for (const std::int64_t t : {1, 7, 19}) {
      const torch::Tensor x_vp = sigmas.to_vp(x, t);
      const torch::Tensor eps = teacher->predict_eps(x_vp, at(t), teacher->encode({{"state", obs}}));
      const torch::Tensor expected = sigmas.x0_from_eps_ve(x, eps, t) + sigmas.sigma_min() * eps;
      const torch::Tensor got = student->forward(x, at(t), student->encode({{"state", obs}}));
      INFO("t = " << t << ", sigma = " << sigmas.sigma(t));
      CHECK(test::max_abs_diff(got, expected) < 2e-4 * std::max(1.0, sigmas.sigma(t)));
      CHECK(test::max_abs_diff(student->jump_from_vp(x_vp, t, student->encode({{"state", obs}})), got) <
            2e-4 * std::max(1.0, sigmas.sigma(t)));
    }
  }
}
