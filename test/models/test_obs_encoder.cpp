// Observation encoders: time-major flattening, rgb feature sizes, DP's exact per-camera parameter
// count, crops (center in eval, random in train), and the spatial soft-argmax.
#include <torch/torch.h>

#include <catch2/catch.hpp>

#include "hcp/core/error.h"
#include "hcp/models/crop_randomizer.h"
#include "hcp/models/obs_encoder.h"
#include "hcp/models/parameter_count.h"
#include "hcp/models/resnet18_gn.h"
#include "hcp/models/spatial_softmax.h"

using namespace hcp::models;

namespace {

ObsKeySpec low_dim(const std::string& name, int64_t d) { return {name, ObsKeyType::LowDim, {d}}; }
ObsKeySpec rgb(const std::string& name, int64_t h, int64_t w) {
  return {name, ObsKeyType::Rgb, {3, h, w}};
}

// ModuleHolder's forwarding constructor cannot take a braced list: build through a function.
ObsEncoder make(std::vector<ObsKeySpec> keys, int64_t n_obs_steps,
                const ObsEncoderSettings& settings = {}) {
  return ObsEncoder(std::move(keys), n_obs_steps, settings);
}

}  // namespace

TEST_CASE("low-dim observations are flattened time-major with no parameters", "[obs_encoder]") {
  auto enc = make({low_dim("state", 3)}, 2);
  CHECK(count_parameters(*enc) == 0);
  CHECK(enc->output_dim() == 6);
  const auto x = torch::arange(4 * 2 * 3, torch::kFloat32).reshape({4, 2, 3});
  const auto out = enc->forward({{"state", x}, {"unused", torch::zeros({1})}});
  REQUIRE(out.sizes() == torch::IntArrayRef({4, 6}));
  for (int b = 0; b < 4; ++b) {
    for (int t = 0; t < 2; ++t) {
      for (int d = 0; d < 3; ++d)
        CHECK(out[b][t * 3 + d].item<float>() == x[b][t][d].item<float>());
    }
  }
}

TEST_CASE("several low-dim keys are concatenated per step in key-name order", "[obs_encoder]") {
  // Listed out of order on purpose: "a" comes before "b" in the feature.
  auto enc = make({low_dim("b", 1), low_dim("a", 2)}, 2);
  CHECK(enc->output_dim() == 6);
  const auto a = torch::tensor({1.0f, 2.0f, 3.0f, 4.0f}).reshape({1, 2, 2});  // t0: 1 2, t1: 3 4
  const auto b = torch::tensor({10.0f, 20.0f}).reshape({1, 2, 1});            // t0: 10, t1: 20
  const auto out = enc->forward({{"a", a}, {"b", b}});
  CHECK(torch::equal(out, torch::tensor({{1.0f, 2.0f, 10.0f, 3.0f, 4.0f, 20.0f}})));
  // A missing key names itself; a wrong number of steps is rejected.
  CHECK_THROWS_WITH(enc->forward({{"a", a}}), Catch::Contains("missing key 'b'"));
  CHECK_THROWS_AS(enc->forward({{"a", a}, {"b", torch::zeros({1, 3, 1})}}), hcp::Error);
}

TEST_CASE("one camera encoder has DP's 11,197,088 parameters", "[obs_encoder]") {
  // ResNet-18 trunk 11,176,512 (GroupNorm has BatchNorm's parameter count) + 1x1 conv 512 -> 32
  // (16,416) + Linear(64, 64) (4,160).
  CHECK(count_parameters(*hcp::models::ResNet18Gn(3)) == 11176512);
  auto enc = make({rgb("image", 96, 96)}, 2);
  CHECK(count_parameters(*enc) == 11197088);
  const auto params = enc->named_parameters();
  CHECK(params.find("rgb.image.backbone.layer4.1.conv2.weight") != nullptr);
  CHECK(params.find("rgb.image.pool.nets.weight") != nullptr);
  // Every BatchNorm is a GroupNorm(C / 16, C): no running statistics anywhere.
  for (const auto& b : enc->named_buffers()) CHECK_THAT(b.key(), !Catch::Contains("running"));
}

TEST_CASE("rgb features: [B, To * 64] for one camera, [B, To * (128 + D)] for two + low-dim",
          "[obs_encoder]") {
  torch::manual_seed(0);
  torch::NoGradGuard no_grad;
  ObsEncoderSettings s;  // 84 x 84 crops from 96 x 96 images
  auto one = make({rgb("image", 96, 96)}, 2, s);
  one->eval();
  const auto out1 = one->forward({{"image", torch::rand({3, 2, 3, 96, 96}) * 2 - 1}});
  CHECK(out1.sizes() == torch::IntArrayRef({3, 2 * 64}));
  CHECK(one->output_dim() == 128);
  CHECK((out1 >= 0).all().item<bool>());  // after the ReLU
  CHECK_THROWS_WITH(one->forward({{"image", torch::zeros({3, 2, 3, 96, 96}, torch::kUInt8)}}),
                    Catch::Contains("must be float"));

  auto two = make({low_dim("agent_pos", 2), rgb("wrist", 96, 96), rgb("front", 96, 96)}, 2, s);
  CHECK(two->output_dim() == 2 * (64 * 2 + 2));
  CHECK(count_parameters(*two) == 2 * 11197088);  // own weights per camera
  CHECK(two->keys()[0].name == "front");
  CHECK(two->keys()[1].name == "wrist");
  CHECK(two->keys()[2].name == "agent_pos");
  two->eval();
  const auto pos = torch::randn({2, 2, 2});
  const auto front = torch::rand({2, 2, 3, 96, 96}) * 2 - 1;
  const auto wrist = torch::rand({2, 2, 3, 96, 96}) * 2 - 1;
  const auto out2 = two->forward({{"agent_pos", pos}, {"front", front}, {"wrist", wrist}});
  REQUIRE(out2.sizes() == torch::IntArrayRef({2, 2 * 130}));
  // Step t occupies [t * 130, (t + 1) * 130): front 64, wrist 64, then agent_pos.
  CHECK(torch::equal(out2.narrow(1, 128, 2), pos.select(1, 0)));
  CHECK(torch::equal(out2.narrow(1, 130 + 128, 2), pos.select(1, 1)));
  // The cameras have their own weights: swapping the images changes the features.
  const auto swapped = two->forward({{"agent_pos", pos}, {"front", wrist}, {"wrist", front}});
  CHECK_FALSE(torch::allclose(swapped.narrow(1, 0, 64), out2.narrow(1, 64, 64)));
}

TEST_CASE("center crop is deterministic in eval, random crops vary in train", "[obs_encoder]") {
  CropRandomizer crop(84, 84);
  // Each pixel holds its own flat index, so a crop tells where it was taken.
  const auto image = torch::arange(96 * 96, torch::kFloat32).reshape({1, 1, 96, 96});
  const auto batch = image.expand({16, 1, 96, 96}).contiguous();

  crop->eval();
  const auto c1 = crop->forward(batch);
  const auto c2 = crop->forward(batch);
  REQUIRE(c1.sizes() == torch::IntArrayRef({16, 1, 84, 84}));
  CHECK(torch::equal(c1, c2));
  CHECK(c1[0][0][0][0].item<float>() == 6 * 96 + 6);  // (96 - 84) / 2 = 6
  CHECK(hcp::models::center_crop_offset(7, 4) == 2);  // round(1.5) = 2
  CHECK(hcp::models::center_crop_offset(9, 4) == 2);  // round(2.5) = 2 (half to even)

  crop->train();
  torch::manual_seed(3);
  const auto r = crop->forward(batch);
  REQUIRE(r.sizes() == torch::IntArrayRef({16, 1, 84, 84}));
  const auto corners = r.select(1, 0).select(1, 0).select(1, 0);  // [16] top-left indices
  const auto top = (corners / 96).floor(), left = corners - top * 96;
  CHECK((top >= 0).all().item<bool>());
  CHECK((top < 12).all().item<bool>());  // DP draws offsets in [0, H - ch)
  CHECK((left < 12).all().item<bool>());
  CHECK((corners != corners[0]).any().item<bool>());  // not all the same crop
  // Each crop is a contiguous window: one step right is +1, one step down is +96.
  CHECK(torch::equal(r.select(3, 1) - r.select(3, 0), torch::ones({16, 1, 84})));
  CHECK(torch::equal(r.select(2, 1) - r.select(2, 0), torch::full({16, 1, 84}, 96.0f)));
  const auto r2 = crop->forward(batch);
  CHECK_FALSE(torch::equal(r, r2));

  // Through the encoder: eval is deterministic, train is not.
  torch::NoGradGuard no_grad;
  auto enc = make({rgb("image", 96, 96)}, 1);
  const auto images = torch::rand({2, 1, 3, 96, 96}) * 2 - 1;
  enc->eval();
  CHECK(torch::equal(enc->forward({{"image", images}}), enc->forward({{"image", images}})));
  enc->train();
  CHECK_FALSE(torch::equal(enc->forward({{"image", images}}), enc->forward({{"image", images}})));
}

TEST_CASE("SpatialSoftmax returns the (x, y) of a single hot pixel", "[obs_encoder]") {
  // Two keypoint maps from two channels; the 1x1 conv set to the identity so that each keypoint
  // sees one channel.
  SpatialSoftmax ss(2, 5, 7, 2);
  {
    torch::NoGradGuard no_grad;
    auto params = ss->named_parameters();
    params["nets.weight"].copy_(torch::eye(2).reshape({2, 2, 1, 1}));
    params["nets.bias"].zero_();
  }
  auto features = torch::zeros({1, 2, 5, 7});
  features[0][0][1][6] = 100.0;  // channel 0: row 1, column 6
  features[0][1][4][0] = 100.0;  // channel 1: row 4, column 0
  const auto kp = ss->forward(features);
  REQUIRE(kp.sizes() == torch::IntArrayRef({1, 2, 2}));
  // x = linspace(-1, 1, 7)[col], y = linspace(-1, 1, 5)[row]
  CHECK(kp[0][0][0].item<float>() == Approx(1.0).margin(1e-4));
  CHECK(kp[0][0][1].item<float>() == Approx(-0.5).margin(1e-4));
  CHECK(kp[0][1][0].item<float>() == Approx(-1.0).margin(1e-4));
  CHECK(kp[0][1][1].item<float>() == Approx(1.0).margin(1e-4));
  // A flat map puts the keypoint at the center.
  const auto center = ss->forward(torch::zeros({1, 2, 5, 7}));
  CHECK(center.abs().max().item<float>() == Approx(0.0).margin(1e-6));
}

TEST_CASE("bad encoder specs are configuration errors", "[obs_encoder]") {
  const ObsEncoderSettings s;
  CHECK_THROWS_AS(make({}, 2, s), hcp::ConfigError);
  CHECK_THROWS_AS(make({low_dim("a", 2), low_dim("a", 3)}, 2, s), hcp::ConfigError);
  CHECK_THROWS_AS(make({low_dim("a.b", 2)}, 2, s), hcp::ConfigError);
  CHECK_THROWS_WITH(make({rgb("small", 64, 64)}, 2, s),
                    Catch::Contains("observation key 'small'") && Catch::Contains("crop"));
  ObsEncoderSettings no_crop;
  no_crop.crop = false;
  auto full = make({rgb("small", 64, 64)}, 1, no_crop);  // no crop: the whole image
  torch::NoGradGuard no_grad;
  CHECK(full->forward({{"small", torch::zeros({1, 1, 3, 64, 64})}}).sizes() ==
        torch::IntArrayRef({1, 64}));
}
