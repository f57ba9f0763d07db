#include "hcp/exporting/script_encoder.h"

#include <algorithm>
#include <numeric>

#include "hcp/core/text.h"
#include "hcp/models/crop_randomizer.h"
#include "hcp/models/obs_encoder.h"
#include "hcp/models/resnet18_gn.h"

namespace hcp::exporting {
namespace {

namespace jit = torch::jit;

// torchvision's BasicBlock with GroupNorm(C / 16, C) (models::BasicBlockGn).
std::string basic_block_source(bool downsample) {
  std::string s = R"JIT(
def forward(self, x: Tensor) -> Tensor:
    out = torch.conv2d(x, self.conv1_weight, None, [self.stride, self.stride], [1, 1])
    out = torch.relu(torch.group_norm(out, self.groups, self.norm1_weight, self.norm1_bias, 1e-05, True))
    out = torch.conv2d(out, self.conv2_weight, None, [1, 1], [1, 1])
    out = torch.group_norm(out, self.groups, self.norm2_weight, self.norm2_bias, 1e-05, True)
)JIT";
  s += downsample ? R"JIT(    identity = torch.conv2d(x, self.down_weight, None, [self.stride, self.stride], [0, 0])
    identity = torch.group_norm(identity, self.groups, self.down_norm_weight, self.down_norm_bias, 1e-05, True)
    return torch.relu(out + identity)
)JIT"
                  : "    return torch.relu(out + x)\n";
  return s;
}

jit::Module basic_block(ScriptBuilder& b, TensorSource t, std::int64_t in, std::int64_t out,
                        std::int64_t stride) {
  const bool downsample = stride != 1 || in != out;
  jit::Module m = b.instance(downsample ? "BasicBlockGnDown" : "BasicBlockGn");
  add_parameter(m, "conv1_weight", t.take("conv1.weight"));
  add_parameter(m, "norm1_weight", t.take("norm1.weight"));
  add_parameter(m, "norm1_bias", t.take("norm1.bias"));
  add_parameter(m, "conv2_weight", t.take("conv2.weight"));
  add_parameter(m, "norm2_weight", t.take("norm2.weight"));
  add_parameter(m, "norm2_bias", t.take("norm2.bias"));
  if (downsample) {
    add_parameter(m, "down_weight", t.take("downsample.0.weight"));
    add_parameter(m, "down_norm_weight", t.take("downsample.1.weight"));
    add_parameter(m, "down_norm_bias", t.take("downsample.1.bias"));
  }
  add_int(m, "stride", stride);
  add_int(m, "groups", out / 16);
  b.define_once(m, basic_block_source(downsample));
  return m;
}

constexpr const char* kResNet = R"JIT(
def forward(self, images: Tensor) -> Tensor:
    x = torch.conv2d(images, self.conv1_weight, None, [2, 2], [3, 3])
    x = torch.relu(torch.group_norm(x, 4, self.norm1_weight, self.norm1_bias, 1e-05, True))
    x = torch.max_pool2d(x, [3, 3], [2, 2], [1, 1], [1, 1], False)
    x = self.layer1_1.forward(self.layer1_0.forward(x))
    x = self.layer2_1.forward(self.layer2_0.forward(x))
    x = self.layer3_1.forward(self.layer3_0.forward(x))
    return self.layer4_1.forward(self.layer4_0.forward(x))
)JIT";

jit::Module resnet(ScriptBuilder& b, TensorSource t) {
  jit::Module m = b.instance("ResNet18Gn");
  add_parameter(m, "conv1_weight", t.take("conv1.weight"));
  add_parameter(m, "norm1_weight", t.take("norm1.weight"));  // GroupNorm(64 / 16, 64)
  add_parameter(m, "norm1_bias", t.take("norm1.bias"));
  const std::int64_t widths[] = {64, 64, 128, 256, 512};
  for (int layer = 1; layer <= 4; ++layer) {
    const std::int64_t in = widths[layer - 1], out = widths[layer];
    const std::string name = "layer" + std::to_string(layer);
    m.register_module(name + "_0", basic_block(b, t.under(name + ".0."), in, out, layer == 1 ? 1 : 2));
    m.register_module(name + "_1", basic_block(b, t.under(name + ".1."), out, out, 1));
  }
  b.define_once(m, kResNet);
  return m;
}

// robomimic's SpatialSoftmax (models::SpatialSoftmax): expected keypoint coordinates.
constexpr const char* kSpatialSoftmax = R"JIT(
def forward(self, features: Tensor) -> Tensor:
    maps = torch.conv2d(features, self.nets_weight, self.nets_bias)
    logits = maps.reshape([-1, self.height * self.width])
    attention = torch.softmax(logits / self.temperature, -1)
    x = (self.pos_x * attention).sum(1, True)
    y = (self.pos_y * attention).sum(1, True)
    return torch.cat([x, y], 1).view([-1, self.num_keypoints, 2])
)JIT";

jit::Module spatial_softmax(ScriptBuilder& b, TensorSource t, std::int64_t height,
                            std::int64_t width, std::int64_t keypoints) {
  jit::Module m = b.instance("SpatialSoftmax");
  add_parameter(m, "nets_weight", t.take("nets.weight"));
  add_parameter(m, "nets_bias", t.take("nets.bias"));
  add_buffer(m, "temperature", t.take("temperature"));
  add_buffer(m, "pos_x", t.take("pos_x"));
  add_buffer(m, "pos_y", t.take("pos_y"));
  add_int(m, "height", height);
  add_int(m, "width", width);
  add_int(m, "num_keypoints", keypoints);
  b.define_once(m, kSpatialSoftmax);
  return m;
}

// One camera (models::RgbEncoder) in eval mode: the center crop, the trunk, the keypoints.
constexpr const char* kRgbEncoder = R"JIT(
def forward(self, images: Tensor) -> Tensor:
    x = images
    if self.crop:
        x = x.narrow(2, self.crop_top, self.crop_height).narrow(3, self.crop_left, self.crop_width)
    x = self.pool.forward(self.backbone.forward(x)).flatten(1)
    return torch.relu(torch.linear(x, self.linear_weight, self.linear_bias))
)JIT";

jit::Module rgb_encoder(ScriptBuilder& b, TensorSource t, const std::vector<std::int64_t>& shape,
                        const models::ObsEncoderSettings& s) {
  jit::Module m = b.instance("RgbEncoder");
  const std::int64_t h = s.crop ? s.crop_height : shape[1];
  const std::int64_t w = s.crop ? s.crop_width : shape[2];
  add_bool(m, "crop", s.crop);
  add_int(m, "crop_top", s.crop ? models::center_crop_offset(shape[1], h) : 0);
  add_int(m, "crop_left", s.crop ? models::center_crop_offset(shape[2], w) : 0);
  add_int(m, "crop_height", h);
  add_int(m, "crop_width", w);
  m.register_module("backbone", resnet(b, t.under("backbone.")));
  m.register_module("pool", spatial_softmax(b, t.under("pool."),
                                            models::ResNet18GnImpl::output_size(h),
                                            models::ResNet18GnImpl::output_size(w), s.num_keypoints));
  add_parameter(m, "linear_weight", t.take("linear.weight"));
  add_parameter(m, "linear_bias", t.take("linear.bias"));
  b.define_once(m, kRgbEncoder);
  return m;
}

std::int64_t product(const std::vector<std::int64_t>& shape) {
  return std::accumulate(shape.begin(), shape.end(), std::int64_t{1}, std::multiplies<std::int64_t>());
}

}  // namespace

jit::Module script_obs_encoder(ScriptBuilder& b, TensorSource t,
                               const std::vector<models::ObsKeySpec>& keys_in,
                               std::int64_t n_obs_steps, const models::ObsEncoderSettings& s) {
  // Feature order as the eager encoder: cameras by name, then low-dim keys by name.
  std::vector<models::ObsKeySpec> keys = keys_in;
  std::stable_sort(keys.begin(), keys.end(), [](const models::ObsKeySpec& a, const models::ObsKeySpec& c) {
    const bool a_rgb = a.type == models::ObsKeyType::Rgb, c_rgb = c.type == models::ObsKeyType::Rgb;
    if (a_rgb != c_rgb) return a_rgb;
    return a.name < c.name;
  });
  jit::Module m = b.instance("ObsEncoder");
  const std::string to = std::to_string(n_obs_steps);
  std::string src = "\ndef forward(self, obs: Dict[str, Tensor]) -> Tensor:\n";
  src += "    batch = obs[" + string_literal(keys.front().name) + "].size(0)\n";
  std::vector<std::string> features;
  std::int64_t step_dim = 0;
  for (const auto& key : keys) {
    const std::string var = "f_" + identifier(key.name);
    const std::string value = "obs[" + string_literal(key.name) + "]";
    if (key.type == models::ObsKeyType::Rgb) {
      const std::string module = "rgb_" + identifier(key.name);
      m.register_module(module, rgb_encoder(b, t.under("rgb." + key.name + "."), key.shape, s));
      src += "    " + var + " = self." + module + ".forward(" + value + ".reshape([batch * " + to +
             ", " + std::to_string(key.shape[0]) + ", " + std::to_string(key.shape[1]) + ", " +
             std::to_string(key.shape[2]) + "]))\n";
      step_dim += models::RgbEncoderImpl::kFeatureDim;
    } else {
      src += "    " + var + " = " + value + ".reshape([batch * " + to + ", " +
             std::to_string(product(key.shape)) + "])\n";
      step_dim += product(key.shape);
    }
    features.push_back(var);
  }
  src += "    return torch.cat([" + join(features, ", ") + "], 1).reshape([batch, " +
         std::to_string(n_obs_steps * step_dim) + "])\n";
  add_int(m, "output_dim", n_obs_steps * step_dim);
  b.define_once(m, src);
  return m;
}

}  // namespace hcp::exporting
