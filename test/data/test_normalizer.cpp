// The limits normalizer: DP's formulas, the constant-dimension rule, images, round trips, saving.
#include <catch2/catch.hpp>

#include <torch/torch.h>

#include "hcp/core/error.h"
#include "hcp/data/normalizer.h"
#include "test/support/temp_dir.h"

using hcp::data::Episode;
using hcp::data::FieldNormalizer;
using hcp::data::Normalizer;

TEST_CASE("limits normalization maps each dimension's [min, max] onto [-1, 1]", "[normalizer]") {
  // dim 0 in [0, 4], dim 1 in [-2, -1]
  const auto data = torch::tensor({0.0f, -2.0f, 1.0f, -1.5f, 4.0f, -1.0f}).reshape({3, 2});
  const FieldNormalizer n = FieldNormalizer::fit_limits(data);
  // scale = 2 / (max - min), offset = -1 - scale * min
  CHECK(n.scale[0].item<float>() == Approx(0.5));
  CHECK(n.scale[1].item<float>() == Approx(2.0));
  CHECK(n.offset[0].item<float>() == Approx(-1.0));
  CHECK(n.offset[1].item<float>() == Approx(3.0));
  const auto y = n.normalize(data);
  CHECK(y.min().item<float>() == Approx(-1.0));
  CHECK(y.max().item<float>() == Approx(1.0));
  CHECK(y[1][0].item<float>() == Approx(-0.5));
  CHECK(torch::allclose(n.unnormalize(y), data, 1e-6, 1e-6));
}

TEST_CASE("a constant dimension gets scale 1 and offset -min", "[normalizer]") {
  const auto data = torch::tensor({3.0f, 1.0f, 3.00001f, 2.0f, 3.0f, 5.0f}).reshape({3, 2});
  const FieldNormalizer n = FieldNormalizer::fit_limits(data);
  CHECK(n.scale[0].item<float>() == Approx(1.0));   // range 1e-5 < 1e-4
  CHECK(n.offset[0].item<float>() == Approx(-3.0));
  CHECK(n.normalize(data)[0][0].item<float>() == Approx(0.0).margin(1e-6));
  CHECK(n.scale[1].item<float>() == Approx(0.5));   // an ordinary dimension beside it
  CHECK(torch::allclose(n.unnormalize(n.normalize(data)), data, 1e-6, 1e-6));
}

TEST_CASE("normalization broadcasts over batch and time axes", "[normalizer]") {
  const auto data = torch::rand({50, 3});
  const FieldNormalizer n = FieldNormalizer::fit_limits(data);
  const auto batch = torch::rand({4, 16, 3});
  const auto y = n.normalize(batch);
  CHECK(y.sizes() == batch.sizes());
  CHECK(torch::allclose(y[2][5], n.normalize(batch[2][5])));
  CHECK(torch::allclose(n.unnormalize(y), batch, 1e-5, 1e-6));
}

TEST_CASE("images use x * 2 - 1", "[normalizer]") {
  const FieldNormalizer n = FieldNormalizer::image_range();
  const auto x = torch::tensor({0.0f, 0.25f, 1.0f});
  CHECK(torch::allclose(n.normalize(x), torch::tensor({-1.0f, -0.5f, 1.0f})));
}

TEST_CASE("fit covers actions and every observation key across episodes", "[normalizer]") {
  std::vector<Episode> episodes(2);
  episodes[0].actions = torch::tensor({0.0f, 1.0f}).reshape({2, 1});
  episodes[0].obs["state"] = torch::tensor({0.0f, 10.0f}).reshape({2, 1});
  episodes[0].obs["image"] = torch::zeros({2, 4, 4, 3}, torch::kUInt8);
  episodes[1].actions = torch::tensor({-1.0f}).reshape({1, 1});
  episodes[1].obs["state"] = torch::tensor({20.0f}).reshape({1, 1});
  episodes[1].obs["image"] = torch::zeros({1, 4, 4, 3}, torch::kUInt8);
  const Normalizer n = Normalizer::fit(episodes);
  CHECK(n.keys() == std::vector<std::string>{"action", "image", "state"});
  CHECK(n.at("action").scale[0].item<float>() == Approx(1.0));    // [-1, 1]
  CHECK(n.at("state").scale[0].item<float>() == Approx(0.1));     // [0, 20]
  CHECK(n.at("image").scale[0].item<float>() == Approx(2.0));
  CHECK_THROWS_WITH(n.at("missing"), Catch::Contains("no key 'missing'"));
}

TEST_CASE("a saved normalizer loads back identical, a bad file is one clear error", "[normalizer]") {
  hcp::test::TempDir dir;
  Normalizer n;
  n.set("action", FieldNormalizer::fit_limits(torch::rand({10, 2})));
  n.set("state", FieldNormalizer::fit_limits(torch::rand({10, 4})));
  const auto path = dir.path() / "normalizer.pt";
  n.save(path);
  const Normalizer back = Normalizer::load(path);
  CHECK(back.keys() == n.keys());
  for (const auto& key : n.keys()) {
    CHECK(torch::equal(back.at(key).scale, n.at(key).scale));
    CHECK(torch::equal(back.at(key).offset, n.at(key).offset));
  }
  const auto junk = dir.write("junk.pt", "not an archive");
  CHECK_THROWS_WITH(Normalizer::load(junk), Catch::Contains("junk.pt: not a normalizer"));
  CHECK_THROWS_AS(Normalizer::load(dir.path() / "absent.pt"), hcp::Error);
}
