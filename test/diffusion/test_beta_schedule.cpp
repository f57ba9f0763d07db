// Beta schedules and alphas_cumprod (docs/teacher.md, the paper's Eq. 2): the independent
// reference to 1e-12, the defining formulas at chosen points, validation and YAML parsing of the
// settings. Torch-free.
#include <catch2/catch.hpp>
#include <cmath>

#include "hcp/core/config.h"
#include "hcp/core/error.h"
#include "hcp/core/settings_io.h"
#include "hcp/diffusion/beta_schedule.h"
#include "hcp/diffusion/noise_schedule_settings.h"
#include "test/diffusion/reference_schedules.h"
#include "test/support/skip.h"

using namespace hcp::diffusion;

namespace {

NoiseScheduleSettings settings_for(const std::string& beta_schedule, int64_t k) {
  NoiseScheduleSettings s;
  s.beta_schedule = beta_schedule;
  s.num_train_timesteps = k;
  return s;
}

double cosine_f(double u) {
  const double c = std::cos((u + 0.008) / 1.008 * M_PI / 2.0);
  return c * c;
}

}  // namespace

TEST_CASE("betas and alphas_cumprod match the reference for K = 80 and 100",
          "[diffusion][shared]") {
  const auto reference = hcp::diffusion::test::load_reference_schedules();
  if (!reference) {
    HCP_SKIP_UNLESS_CI(hcp::diffusion::test::kReferenceSkipped);
  }
  REQUIRE(reference->size() == 4);
  for (const auto& ref : *reference) {
    INFO(ref.name);
    const BetaSchedule s =
        make_beta_schedule(settings_for(ref.beta_schedule, ref.num_train_timesteps));
    REQUIRE(s.betas.size() == static_cast<size_t>(ref.num_train_timesteps));
    REQUIRE(ref.betas.size() == s.betas.size());
    REQUIRE(ref.alphas_cumprod.size() == s.betas.size());
    for (size_t t = 0; t < s.betas.size(); ++t) {
      INFO("t = " << t);
      CHECK(std::abs(s.betas[t] - ref.betas[t]) <= 1e-12);
      CHECK(std::abs(s.alphas_cumprod[t] - ref.alphas_cumprod[t]) <= 1e-12);
      // ac spans 1 .. 2.4e-7: also tight relative to its own size.
      CHECK(std::abs(s.alphas_cumprod[t] - ref.alphas_cumprod[t]) <= 1e-12 * ref.alphas_cumprod[t]);
    }
  }
}

TEST_CASE("the linear schedule runs from beta_start to beta_end", "[diffusion]") {
  const BetaSchedule s = make_beta_schedule(settings_for("linear", 100));
  REQUIRE(s.betas.size() == 100);
  CHECK(s.betas.front() == Approx(1e-4).epsilon(1e-14));
  CHECK(s.betas.back() == Approx(0.02).epsilon(1e-14));
  // evenly spaced: (0.02 - 1e-4) / 99 apart
  CHECK(s.betas[50] - s.betas[49] == Approx((0.02 - 1e-4) / 99.0).epsilon(1e-10));
  CHECK(s.alphas_cumprod[0] == Approx(1.0 - 1e-4).epsilon(1e-15));
  CHECK(s.alphas_cumprod[1] == Approx((1.0 - 1e-4) * (1.0 - s.betas[1])).epsilon(1e-15));
  CHECK(hcp::diffusion::linear_betas(1, 0.3, 0.5) == std::vector<double>{0.3});
}

TEST_CASE("the cosine schedule follows its formula and caps beta at 0.999", "[diffusion]") {
  const BetaSchedule s = make_beta_schedule(settings_for("squaredcos_cap_v2", 100));
  REQUIRE(s.betas.size() == 100);
  // beta_i = 1 - f((i+1)/K) / f(i/K)
  CHECK(s.betas[0] == Approx(1.0 - cosine_f(0.01) / cosine_f(0.0)).epsilon(1e-13));
  CHECK(s.betas[42] == Approx(1.0 - cosine_f(0.43) / cosine_f(0.42)).epsilon(1e-13));
  // The last step would be ~1 (f(1) ~ 0) without the cap.
  CHECK(1.0 - cosine_f(1.0) / cosine_f(0.99) > 0.999);
  CHECK(s.betas.back() == 0.999);
  CHECK(hcp::diffusion::squaredcos_cap_v2_betas(100, 0.5).back() == 0.5);
  for (size_t t = 0; t + 1 < s.betas.size(); ++t) CHECK(s.betas[t] < 0.999);
}

TEST_CASE("alphas_cumprod is the running product of 1 - beta, strictly decreasing in (0, 1)",
          "[diffusion]") {
  CHECK(hcp::diffusion::cumulative_alphas({0.5, 0.5, 0.2}) == std::vector<double>{0.5, 0.25, 0.2});
  for (const std::string name : {"squaredcos_cap_v2", "linear"}) {
    for (int64_t k : {80, 100}) {
      INFO(name << " K = " << k);
      const BetaSchedule s = make_beta_schedule(settings_for(name, k));
      CHECK(s.alphas_cumprod.front() < 1.0);
      CHECK(s.alphas_cumprod.back() > 0.0);
      for (size_t t = 0; t + 1 < s.alphas_cumprod.size(); ++t) {
        CHECK(s.alphas_cumprod[t + 1] < s.alphas_cumprod[t]);
      }
    }
  }
}

TEST_CASE("noise schedule settings are validated", "[diffusion]") {
  NoiseScheduleSettings s;
  CHECK_NOTHROW(hcp::diffusion::validate(s));
  s.num_train_timesteps = 0;
  CHECK_THROWS_AS(make_beta_schedule(s), hcp::ConfigError);
  s = NoiseScheduleSettings();
  s.beta_schedule = "cosine";
  CHECK_THROWS_WITH(make_beta_schedule(s), Catch::Contains("beta_schedule"));
  s = NoiseScheduleSettings();
  s.prediction_type = "sample";
  CHECK_THROWS_AS(hcp::diffusion::validate(s), hcp::ConfigError);
  s = NoiseScheduleSettings();
  s.variance_type = "fixed_large";
  CHECK_THROWS_AS(hcp::diffusion::validate(s), hcp::ConfigError);
  s = settings_for("linear", 100);
  s.beta_start = 0.03;  // above beta_end
  CHECK_THROWS_AS(hcp::diffusion::validate(s), hcp::ConfigError);
  s.beta_schedule = "squaredcos_cap_v2";  // the cosine schedule ignores beta_start / beta_end
  CHECK_NOTHROW(hcp::diffusion::validate(s));
}

TEST_CASE("noise schedule settings parse from YAML with rules and round trip", "[diffusion]") {
  const auto parse = [](const std::string& yaml) {
    return hcp::parse_settings<NoiseScheduleSettings>(hcp::load_config_text(yaml, "s.yaml"));
  };
  const NoiseScheduleSettings s = parse(
      "num_train_timesteps: 80\nbeta_schedule: linear\nbeta_start: 0.001\nclip_sample: false\n"
      "set_alpha_to_one: false\n");
  CHECK(s.num_train_timesteps == 80);
  CHECK(s.beta_schedule == "linear");
  CHECK(s.beta_start == 0.001);
  CHECK(s.beta_end == 0.02);  // default kept
  CHECK_FALSE(s.clip_sample);
  CHECK_FALSE(s.set_alpha_to_one);
  CHECK(s.prediction_type == "epsilon");

  CHECK_THROWS_WITH(parse("num_train_timesteps: 0\n"), Catch::Contains("num_train_timesteps"));
  CHECK_THROWS_WITH(parse("beta_schedule: cosine\n"), Catch::Contains("squaredcos_cap_v2"));
  CHECK_THROWS_AS(parse("prediction_type: v_prediction\n"), hcp::ConfigError);
  CHECK_THROWS_AS(parse("variance_type: learned\n"), hcp::ConfigError);
  CHECK_THROWS_WITH(parse("clip_samples: true\n"), Catch::Contains("clip_sample"));

  const std::string text = hcp::yaml_text(hcp::settings_to_yaml(s));
  const NoiseScheduleSettings back = parse(text);
  CHECK(back.num_train_timesteps == 80);
  CHECK(back.beta_schedule == "linear");
  CHECK(back.beta_start == 0.001);
  CHECK_FALSE(back.set_alpha_to_one);
  CHECK(text.find("variance_type: fixed_small") != std::string::npos);
}
