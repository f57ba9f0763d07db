#include "hcp/models/obs_encoder.h"

#include <algorithm>
#include <numeric>
#include <set>
#include <sstream>

#include "hcp/core/error.h"

namespace hcp::models {
namespace {

std::string shape_text(const std::vector<int64_t>& shape) {
  std::ostringstream out;
  out << '[';
  for (size_t i = 0; i < shape.size(); ++i) out << (i ? ", " : "") << shape[i];
  out << ']';
  return out.str();
}

int64_t product(const std::vector<int64_t>& shape) {
  return std::accumulate(shape.begin(), shape.end(), int64_t{1}, std::multiplies<int64_t>());
}

}  // namespace

// ---- RgbEncoder ---------------------------------------------------------------------------------

RgbEncoderImpl::RgbEncoderImpl(const std::vector<int64_t>& shape,
                               const ObsEncoderSettings& settings) {
  if (shape.size() != 3 || product(shape) <= 0) {
    throw ConfigError("rgb observation shape must be [C, H, W], got " + shape_text(shape));
  }
  int64_t height = shape[1], width = shape[2];
  if (settings.crop) {
    if (settings.crop_height > height || settings.crop_width > width) {
      throw ConfigError("crop " + std::to_string(settings.crop_height) + " x " +
                        std::to_string(settings.crop_width) + " is larger than the image " +
                        std::to_string(height) + " x " + std::to_string(width));
    }
    crop_ = register_module("crop_randomizer",
                            CropRandomizer(settings.crop_height, settings.crop_width));
    height = settings.crop_height;
    width = settings.crop_width;
  }
  backbone_ = register_module("backbone", ResNet18Gn(shape[0]));
  pool_ = register_module(
      "pool", SpatialSoftmax(ResNet18GnImpl::kOutputChannels, ResNet18GnImpl::output_size(height),
                             ResNet18GnImpl::output_size(width), settings.num_keypoints));
  linear_ = register_module("linear", torch::nn::Linear(2 * settings.num_keypoints, kFeatureDim));
}

torch::Tensor RgbEncoderImpl::forward(const torch::Tensor& images) {
  torch::Tensor x = crop_ ? crop_->forward(images) : images;  // [N, C, ch, cw]
  x = pool_->forward(backbone_->forward(x)).flatten(1);       // [N, 2K]
  return torch::relu(linear_->forward(x));                    // [N, 64]
}

// ---- ObsEncoder ---------------------------------------------------------------------------------

ObsEncoderImpl::ObsEncoderImpl(std::vector<ObsKeySpec> keys, int64_t n_obs_steps,
                               const ObsEncoderSettings& settings)
    : n_obs_steps_(n_obs_steps) {
  if (n_obs_steps < 1) throw ConfigError("n_obs_steps must be >= 1");
  if (keys.empty()) throw ConfigError("the observation encoder needs at least one key");
  std::set<std::string> names;
  for (const ObsKeySpec& key : keys) {
    if (key.name.empty() || key.name.find('.') != std::string::npos) {
      throw ConfigError("observation key '" + key.name +
                        "': names must be non-empty and contain no '.'");
    }
    if (!names.insert(key.name).second) {
      throw ConfigError("observation key '" + key.name + "' is listed twice");
    }
    if (key.shape.empty() || product(key.shape) <= 0) {
      throw ConfigError("observation key '" + key.name + "': bad shape " + shape_text(key.shape));
    }
  }
  // Feature order: rgb keys by name, then low-dim keys by name.
  std::stable_sort(keys.begin(), keys.end(), [](const ObsKeySpec& a, const ObsKeySpec& b) {
    const bool a_rgb = a.type == ObsKeyType::Rgb, b_rgb = b.type == ObsKeyType::Rgb;
    if (a_rgb != b_rgb) return a_rgb;
    return a.name < b.name;
  });
  keys_ = std::move(keys);

  std::vector<std::pair<std::string, std::shared_ptr<torch::nn::Module>>> cameras;
  for (const ObsKeySpec& key : keys_) {
    if (key.type == ObsKeyType::Rgb) {
      try {
        rgb_encoders_.emplace_back(key.shape, settings);
      } catch (const ConfigError& e) {
        throw ConfigError("observation key '" + key.name + "': " + e.what());
      }
      cameras.emplace_back(key.name, rgb_encoders_.back().ptr());
      step_dim_ += RgbEncoderImpl::kFeatureDim;
    } else {
      step_dim_ += product(key.shape);
    }
  }
  if (!cameras.empty()) register_module("rgb", torch::nn::ModuleDict(cameras));
}

torch::Tensor ObsEncoderImpl::forward(const std::map<std::string, torch::Tensor>& obs) {
  const int64_t to = n_obs_steps_;
  int64_t batch = -1;
  std::vector<torch::Tensor> features;  // each [B * To, f]
  features.reserve(keys_.size());
  size_t camera = 0;
  for (const ObsKeySpec& key : keys_) {
    const auto it = obs.find(key.name);
    if (it == obs.end()) {
      std::string known;
      for (const auto& item : obs) known += (known.empty() ? "" : ", ") + item.first;
      throw Error("observation encoder: missing key '" + key.name +
                  "' (got: " + (known.empty() ? "none" : known) + ")");
    }
    const torch::Tensor& x = it->second;
    if (batch < 0 && x.dim() > 0) batch = x.size(0);
    std::vector<int64_t> expected{batch, to};
    expected.insert(expected.end(), key.shape.begin(), key.shape.end());
    if (x.sizes() != torch::IntArrayRef(expected)) {
      throw Error("observation encoder: key '" + key.name + "' must be " + shape_text(expected) +
                  " [B, To, ...], got " + shape_text(x.sizes().vec()));
    }
    if (key.type == ObsKeyType::Rgb) {
      if (!x.is_floating_point()) {
        throw Error("observation encoder: image key '" + key.name +
                    "' must be float, normalized to [-1, 1] (got " +
                    std::string(toString(x.scalar_type())) + ")");
      }
      const torch::Tensor images =
          x.reshape({batch * to, key.shape[0], key.shape[1], key.shape[2]});
      features.push_back(rgb_encoders_[camera++]->forward(images));  // [B * To, 64]
    } else {
      features.push_back(x.reshape({batch * to, product(key.shape)}));  // [B * To, D]
    }
  }
  // [B * To, F] -> [B, To * F]: row b * To + t holds step t of sample b, so this is time-major.
  return torch::cat(features, /*dim=*/1).reshape({batch, to * step_dim_});
}

}  // namespace hcp::models
