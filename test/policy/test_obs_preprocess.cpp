// Observation plumbing between datasets, the Policy contract and the model.
#include <torch/torch.h>

#include <catch2/catch.hpp>
#include <limits>

#include "hcp/core/error.h"
#include "hcp/policy/obs_preprocess.h"

using namespace hcp;

namespace {
policy::PolicyShape image_and_state() {
  policy::PolicyShape shape;
  shape.obs.push_back({"agent_pos", models::ObsKeyType::LowDim, {2}});
  shape.obs.push_back({"image", models::ObsKeyType::Rgb, {3, 4, 5}});
  shape.action_dim = 2;
  return shape;
}
}  // namespace

TEST_CASE("stored uint8 HWC images become float CHW in [0, 1]", "[policy]") {
  auto image = torch::zeros({1, 2, 4, 5, 3}, torch::kUInt8);
  image[0][1][3][4][2] = 255;  // step 1, row 3, column 4, channel 2
  const auto obs = policy::to_policy_obs({{"image", image}, {"agent_pos", torch::ones({1, 2, 2})}},
                                         image_and_state());
  REQUIRE(obs.at("image").sizes() == std::vector<int64_t>{1, 2, 3, 4, 5});
  CHECK(obs.at("image").scalar_type() == torch::kFloat32);
  CHECK(obs.at("image")[0][1][2][3][4].item<float>() == 1.0f);
  CHECK(obs.at("image").sum().item<float>() == 1.0f);
}

TEST_CASE("check_obs names the key and the expected shape", "[policy]") {
  const auto shape = image_and_state();
  policy::ObsBatch obs{{"agent_pos", torch::zeros({3, 2, 2})}, {"image", torch::zeros({3, 2, 3, 4, 5})}};
  CHECK_NOTHROW(policy::check_obs(obs, shape, 2));
  obs["agent_pos"] = torch::zeros({3, 2, 3});
  CHECK_THROWS_WITH(policy::check_obs(obs, shape, 2),
                    "observation 'agent_pos' has shape [3, 2, 3], expected [B, 2, 2]");
  obs.erase("agent_pos");
  CHECK_THROWS_WITH(policy::check_obs(obs, shape, 2), Catch::Contains("'agent_pos' is missing"));
}

TEST_CASE("check_obs_finite names the first key and index with a NaN or Inf", "[policy]") {
  const auto shape = image_and_state();
  policy::ObsBatch obs{{"agent_pos", torch::zeros({3, 2, 2})},
                       {"image", torch::zeros({3, 2, 3, 4, 5})}};
  CHECK_NOTHROW(policy::check_obs_finite(obs, shape));
  obs["image"][2][1][0][3][4] = std::numeric_limits<float>::infinity();
  CHECK_THROWS_WITH(policy::check_obs_finite(obs, shape),
                    "observation 'image' has a NaN or Inf value at [2, 1, 0, 3, 4] "
                    "(runtime.allow_nonfinite_obs=true passes it to the networks)");
  obs["agent_pos"][0][1][1] = std::numeric_limits<float>::quiet_NaN();
  CHECK_THROWS_WITH(
      policy::check_obs_finite(obs, shape),
      Catch::StartsWith("observation 'agent_pos' has a NaN or Inf value at [0, 1, 1]"));
  // uint8 frames cannot hold a NaN; keys outside the shape are not the policy's
  obs = {{"agent_pos", torch::zeros({3, 2, 2}, torch::kFloat64)},
         {"image", torch::full({3, 2, 4, 5, 3}, 255, torch::kUInt8)},
         {"extra", torch::full({3}, std::numeric_limits<float>::quiet_NaN())}};
  CHECK_NOTHROW(policy::check_obs_finite(obs, shape));
}

TEST_CASE("the policy shape round-trips through its checkpoint JSON", "[policy]") {
  const auto shape = image_and_state();
  const auto back = policy::policy_shape_from_json(policy::policy_shape_json(shape));
  CHECK(policy::policy_shape_json(back) == policy::policy_shape_json(shape));
  CHECK(back.obs.at(1).type == models::ObsKeyType::Rgb);
  CHECK(back.obs.at(1).shape == std::vector<int64_t>{3, 4, 5});
}

TEST_CASE("shape_meta gives the policy shape without a dataset", "[policy]") {
  policy::ShapeMetaSettings meta;
  meta.action_dim = 2;
  meta.obs = {{"keypoints", {20}}};
  const auto shape = policy::resolve_policy_shape(meta, nullptr, {});
  CHECK(shape.action_dim == 2);
  CHECK(shape.obs.at(0).name == "keypoints");
  meta.obs = {{"bad", {2, 2}}};
  CHECK_THROWS_AS(policy::resolve_policy_shape(meta, nullptr, {}), ConfigError);
  CHECK_THROWS_WITH(policy::resolve_policy_shape({}, nullptr, {}), Catch::Contains("no observation keys"));
}
