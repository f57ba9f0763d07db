// The open sampler seam: each type's own keys in the `sampler:` section (read, refused on other
// types, written back), the registry's traits and help, and a new sampler added the documented
// way (docs/architecture.md, "How to add a sampler"): an options struct, a plan builder and one
// registration call, which then samples, reports its NFE and exports like the built-in ones.
#include <torch/torch.h>

#include <catch2/catch.hpp>

#include "hcp/core/error.h"
#include "hcp/exporting/policy_export.h"
#include "hcp/exporting/scripted_policy.h"
#include "hcp/policy/sampler.h"
#include "hcp/policy/sampler_fragment.h"
#include "hcp/policy/samplers/ddim.h"
#include "hcp/policy/samplers/hcp_chain.h"
#include "hcp/policy/teacher_chain.h"
#include "test/support/sampler_fixture.h"
#include "test/support/temp_dir.h"
#include "test/support/tensor_checks.h"

using namespace hcp;

namespace {

policy::SamplerSettings parse_sampler(const std::string& section) {
  return policy::parse_sampler_settings("sampler: " + section + "\n", "s.yaml");
}

// ---- a new sampler, as a contributor adds one
// ---------------------------------------------------- In the repository this would be
// hcp/policy/samplers/ddim_denoise.cpp plus X(ddim_denoise) in samplers/builtin_samplers.cpp: N_s
// DDIM steps with its own `eta`, then the teacher's x0_hat.
struct DdimDenoiseOptions {
  double eta = 0.0;
  bool clip_output = true;
};

template <class V>
void visit_fields(V& v, DdimDenoiseOptions& s) {
  v.field("eta", s.eta, Rule().min(0).max(1));
  v.field("clip_output", s.clip_output);
}

void register_ddim_denoise(policy::SamplerRegistry& registry) {
  registry.add<DdimDenoiseOptions>(
      "test_ddim_denoise",
      {"N_s DDIM steps with eta, then the teacher's x0_hat   NFE = N_s + 1", false,
       policy::SwitchPoint::after_prefix},
      [](const policy::SamplerContext& c, const DdimDenoiseOptions& o) {
        policy::SamplerPlan plan;
        plan.teacher_steps = c.chain_steps(0, c.prefix(), /*ddim=*/true, o.eta);
        const std::int64_t t_s = c.switch_timestep();
        if (t_s >= 0) plan.teacher_steps.push_back(c.denoise_step(t_s));
        plan.clamp_output = o.clip_output;
        return plan;
      });
}

// The process-wide registry holds it from the first call on (test cases share the process).
void ensure_registered() {
  if (!policy::sampler_registry().has("test_ddim_denoise")) {
    register_ddim_denoise(policy::sampler_registry());
  }
}

}  // namespace

TEST_CASE("each sampler type reads its own section of the sampler section", "[policy][sampler]") {
  const policy::SamplerSettings chain = parse_sampler(
      "{type: hcp_chain, prefix_steps: 6, hcp_chain: {chain_times: [9, 4], gamma: 0.5}}");
  CHECK(chain.prefix_steps.steps == 6);
  CHECK(chain.sections.get<policy::HcpChainOptions>("hcp_chain").chain_times ==
        std::vector<std::int64_t>{9, 4});
  CHECK(chain.sections.get<policy::HcpChainOptions>("hcp_chain").gamma == 0.5);
  CHECK(parse_sampler("{type: ddim, ddim: {eta: 0.25}}")
            .sections.get<policy::DdimOptions>("ddim")
            .eta == 0.25);
  // A type without a section reads as its defaults.
  CHECK(chain.sections.get<policy::DdimOptions>("ddim").eta == 0.0);

  SECTION("another type's section is read too, as env.<type> sections are, and left alone") {
    // A base config can set sampler.ddim.eta while a sweep switches the type.
    const auto hcp = parse_sampler("{type: hcp, ddim: {eta: 0.5}}");
    CHECK(hcp.sections.get<policy::DdimOptions>("ddim").eta == 0.5);
    CHECK(policy::sampler_key_yaml(hcp) == policy::sampler_key_yaml(parse_sampler("{type: hcp}")));
    CHECK_THROWS_WITH(parse_sampler("{type: hcp, ddim: {eta: 2.0}}"),  // still checked
                      Catch::Contains("sampler.ddim.eta"));
  }
  SECTION("a type's key in the old flat form is refused, naming where it goes") {
    CHECK_THROWS_WITH(parse_sampler("{type: ddim, eta: 0.5}"),
                      Catch::Contains("s.yaml:1") &&
                          Catch::Contains("sampler.eta: a key of type ddim's own section: write "
                                          "it as sampler.ddim.eta"));
    CHECK_THROWS_WITH(parse_sampler("{type: hcp, chain_times: [3]}"),
                      Catch::Contains("write it as sampler.hcp_chain.chain_times"));
    // with the override syntax of the command line too
    CHECK_THROWS_WITH(
        policy::parse_sampler_settings("sampler: {type: ddim}\n", "s.yaml", {"sampler.eta=0.5"}),
        Catch::Contains("sampler.ddim.eta"));
    CHECK(policy::parse_sampler_settings("sampler: {type: ddim}\n", "s.yaml",
                                         {"sampler.ddim.eta=0.5"})
              .sections.get<policy::DdimOptions>("ddim")
              .eta == 0.5);
  }
  SECTION("unknown keys and types are one error with the line") {
    CHECK_THROWS_WITH(parse_sampler("{type: ddim, ddim: {etta: 1.0}}"),
                      Catch::Contains("sampler.ddim.etta") && Catch::Contains("eta"));
    CHECK_THROWS_WITH(parse_sampler("{type: ddim, prefix_step: 3}"),
                      Catch::Contains("sampler.prefix_step") && Catch::Contains("prefix_steps"));
    CHECK_THROWS_WITH(parse_sampler("{type: dpm}"),
                      Catch::Contains("s.yaml:1") &&
                          Catch::Contains("sampler.type: unknown sampler 'dpm' (known: "));
    CHECK_THROWS_AS(parse_sampler("{type: ddim, ddim: {eta: 2.0}}"), ConfigError);  // its rule
  }
  SECTION("the resolved settings list the common keys and each type's section") {
    const YAML::Node written = settings_to_yaml(chain);
    CHECK(written["hcp_chain"]["chain_times"].size() == 2);
    CHECK(written["hcp_chain"]["gamma"].as<double>() == 0.5);
    CHECK(written["ddim"]["eta"].as<double>() == 0.0);
    CHECK_FALSE(written["hcp"]);  // a type without keys has no section
    CHECK_FALSE(written["eta"]);
    // and they read back to the same settings
    YAML::Node root;
    root["sampler"] = written;
    const auto back = policy::parse_sampler_settings(yaml_text(root), "back.yaml");
    CHECK(back.sections.get<policy::HcpChainOptions>("hcp_chain").chain_times ==
          std::vector<std::int64_t>{9, 4});
  }
  SECTION("the key text holds the common keys and the chosen type's fields alone") {
    // The format the stage folders of `hcp run` are named by (hcp/experiment/stage_key.h).
    CHECK(policy::sampler_key_yaml(chain) ==
          "type: hcp_chain\nnum_inference_steps: 0\nprefix_steps: 6\nrelabel_to: -1\n"
          "chain_times: [9, 4]\ngamma: 0.5\n");
    CHECK(policy::sampler_key_yaml(parse_sampler("{type: ddpm, ddim: {eta: 1.0}}")) ==
          "type: ddpm\nnum_inference_steps: 0\nprefix_steps: 25\nrelabel_to: -1\n");
  }
}

TEST_CASE("the registry knows each type's traits and lists them for help texts",
          "[policy][sampler]") {
  const policy::SamplerRegistry& r = policy::sampler_registry();
  for (const std::string type :
       {"ddpm", "ddim", "hcp", "consistency", "hcp_chain", "hcp_ode", "hcp_denoise"}) {
    INFO(type);
    REQUIRE(r.has(type));
    CHECK_FALSE(r.traits(type).summary.empty());
    CHECK(r.help().find("  " + type + " ") != std::string::npos);
  }
  CHECK(r.traits("consistency").switch_point == policy::SwitchPoint::top);
  CHECK(r.needs_student("hcp_chain"));
  CHECK_FALSE(r.needs_student("ddim"));
  CHECK_THROWS_WITH(r.traits("dpm"), Catch::Contains("sampler.type: unknown sampler 'dpm'"));
  // The built-in fragments are found for `hcp export --sampler`.
  const auto fragments = policy::sampler_fragments();
  for (const std::string name : {"ddpm", "hcp", "hcp_chain", "hcp_no_ts"}) {
    CHECK(std::find(fragments.begin(), fragments.end(), name) != fragments.end());
  }
}

TEST_CASE("a sampler added the documented way samples, counts its NFE and exports",
          "[policy][sampler][export]") {
  ensure_registered();
  const test::SamplerFixture f;
  const policy::SamplerSettings s = parse_sampler(
      "{type: test_ddim_denoise, num_inference_steps: 10, prefix_steps: 4, "
      "test_ddim_denoise: {eta: 0.5}}");
  CHECK(s.sections.get<DdimDenoiseOptions>("test_ddim_denoise").eta == 0.5);
  CHECK(policy::sampler_registry().help().find("test_ddim_denoise") != std::string::npos);
  const std::int64_t t_s = policy::switch_timestep(s, f.models.policy.noise_scheduler);
  REQUIRE(t_s > 0);  // after 4 of the 10 steps on the 20-step grid
  REQUIRE(t_s < 19);

  policy::HybridPolicy eager(f.models, f.normalizer, s);
  CHECK(eager.nfe().teacher == 5);
  CHECK(eager.nfe().student == 0);

  SECTION("it runs its plan: 4 DDIM steps with eta 0.5, then x0_hat at t_s") {
    torch::NoGradGuard no_grad;
    policy::DiffusionModel teacher = f.models.teacher;
    const torch::Tensor cond = f.teacher_cond();
    const auto [ddpm, ddim] = f.schedulers();
    at::Generator g = policy::make_generator(7);
    policy::TeacherChain chain{teacher, &ddpm, &ddim, 10, true, 0.5};
    const torch::Tensor x = chain.run(policy::cpu_randn({5, 8, 1}, g, torch::kCPU), cond, 0, 4, g);
    const torch::Tensor eps = teacher->predict_eps(x, torch::full({5}, t_s, torch::kLong), cond);
    const torch::Tensor x0 = ddpm.predict_x0(eps, t_s, x).clamp(-1.0, 1.0);
    CHECK(test::max_abs_diff(f.run(s, 7).action_pred, f.normalizer.unnormalize("action", x0)) <
          1e-6);
    // Its own keys matter: another eta, other actions.
    auto other = s;
    other.sections.set("test_ddim_denoise", DdimDenoiseOptions{0.0, true});
    CHECK(test::max_abs_diff(f.run(other, 7).action_pred, f.run(s, 7).action_pred) > 1e-5);
  }
  SECTION("the exported archive replays the same plan, with no export code for it") {
    test::TempDir dir;
    exporting::save_exported_policy(exporting::export_policy(eager, {}), dir.path() / "p.pt");
    exporting::ScriptedPolicy loaded = exporting::ScriptedPolicy::load(dir.path() / "p.pt");
    at::Generator g1 = policy::make_generator(3), g2 = policy::make_generator(3);
    const auto a = eager.predict_action(f.obs, g1);
    const auto b = loaded.predict_action(f.obs, g2);
    CHECK(test::max_abs_diff(a.action_pred, b.action_pred) <= 1e-5);
    CHECK(b.nfe == 5);
  }
}
