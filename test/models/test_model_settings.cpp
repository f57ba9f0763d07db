// The models' settings structs: YAML keys, defaults, ranges, and the obs-key type codec.
#include <catch2/catch.hpp>

#include "hcp/core/config.h"
#include "hcp/core/error.h"
#include "hcp/core/settings_io.h"
#include "hcp/models/ema_settings.h"
#include "hcp/models/obs_encoder_settings.h"
#include "hcp/models/obs_key_spec.h"
#include "hcp/models/unet_settings.h"

using namespace hcp;
using namespace hcp::models;

namespace {

template <class S>
S parse_model(const std::string& yaml) {
  ConfigSearch search;
  search.use_embedded = false;
  search.use_environment = false;
  return parse_settings<S>(load_config_text(yaml, "model.yaml", {}, search));
}

}  // namespace

TEST_CASE("UNet settings: DP's defaults and keys", "[model_settings]") {
  const UnetSettings d = parse_model<UnetSettings>("{}");
  CHECK(d.down_dims == std::vector<int64_t>{256, 512, 1024});
  CHECK(d.kernel_size == 5);
  CHECK(d.n_groups == 8);
  CHECK(d.diffusion_step_embed_dim == 256);
  CHECK(d.cond_predict_scale);
  const UnetSettings s = parse_model<UnetSettings>(
      "down_dims: [64, 128, 256]\nkernel_size: 3\nstep_embed_dim: 128\ncond_predict_scale: "
      "false\n");
  CHECK(s.down_dims == std::vector<int64_t>{64, 128, 256});
  CHECK(s.kernel_size == 3);
  CHECK(s.diffusion_step_embed_dim == 128);
  CHECK_FALSE(s.cond_predict_scale);
  CHECK_THROWS_AS(parse_model<UnetSettings>("kernel_size: 0\n"), ConfigError);
  CHECK_THROWS_WITH(parse_model<UnetSettings>("step_embed_dims: 4\n"),
                    Catch::Contains("did you mean 'step_embed_dim'"));
  // Round trip through the writer lists every field.
  const std::string text = yaml_text(settings_to_yaml(s));
  CHECK_THAT(text, Catch::Contains("step_embed_dim: 128"));
}

TEST_CASE("encoder and EMA settings", "[model_settings]") {
  const ObsEncoderSettings e = parse_model<ObsEncoderSettings>("crop_height: 76\ncrop: false\n");
  CHECK(e.crop_height == 76);
  CHECK(e.crop_width == 84);
  CHECK_FALSE(e.crop);
  CHECK(e.num_keypoints == 32);
  const EmaSettings m = parse_model<EmaSettings>("power: 0.6666\nmax_value: 0.999\n");
  CHECK(m.power == Approx(0.6666));
  CHECK(m.max_value == Approx(0.999));
  CHECK(m.inv_gamma == 1.0);
  CHECK_THROWS_AS(parse_model<EmaSettings>("max_value: 2\n"), ConfigError);
}

TEST_CASE("observation key specs parse their type", "[model_settings]") {
  const ObsKeySpec k = parse_model<ObsKeySpec>("name: image\ntype: rgb\nshape: [3, 96, 96]\n");
  CHECK(k.name == "image");
  CHECK(k.type == ObsKeyType::Rgb);
  CHECK(k.shape == std::vector<int64_t>{3, 96, 96});
  CHECK(parse_model<ObsKeySpec>("name: s\nshape: [5]\n").type == ObsKeyType::LowDim);
  CHECK_THROWS_WITH(parse_model<ObsKeySpec>("name: s\ntype: depth\nshape: [5]\n"),
                    Catch::Contains("expected one of low_dim, rgb"));
  CHECK(std::string(to_string(ObsKeyType::LowDim)) == "low_dim");
}
