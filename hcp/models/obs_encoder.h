// Observation encoders of Diffusion Policy (docs/teacher.md): the global conditioning of the UNet
// from the (already normalized) observations of the last To steps.
//
//   low-dim key  [B, To, D...]       -> flattened per step, no parameters
//   rgb key      [B, To, C, H, W]    -> per camera (own weights): crop (random in train(), center
//                                       in eval()) -> ResNet18-GN trunk -> SpatialSoftmax (K
//                                       keypoints) -> flatten 2K -> Linear(2K, 64) -> ReLU
//
// Per step the feature is [rgb cameras in key-name order..., low-dim keys in key-name order...]
// (F values); the To steps are concatenated time-major: out[b, t * F + f]. This is DP's hybrid
// image policy (robomimic VisualCore with GroupNorm, 84 x 84 crops, 32 keypoints): one camera
// encoder has 11,197,088 parameters, and Push-T image (one 96 x 96 camera + agent_pos [2], To = 2)
// gives 2 * (64 + 2) = 132 conditioning values.
#pragma once

#include <torch/torch.h>

#include <map>
#include <string>
#include <vector>

#include "hcp/models/crop_randomizer.h"
#include "hcp/models/obs_encoder_settings.h"
#include "hcp/models/obs_key_spec.h"
#include "hcp/models/resnet18_gn.h"
#include "hcp/models/spatial_softmax.h"

namespace hcp::models {

/// One camera: images [N, C, H, W] (float, normalized to [-1, 1]) -> features [N, 64].
/// Children: "crop_randomizer" (only when cropping), "backbone", "pool", "linear".
class RgbEncoderImpl : public torch::nn::Module {
 public:
  static constexpr int64_t kFeatureDim = 64;  ///< DP / robomimic feature_dimension

  /// shape: the per-step image shape [C, H, W]. Throws ConfigError when the crop does not fit.
  RgbEncoderImpl(const std::vector<int64_t>& shape, const ObsEncoderSettings& settings);
  torch::Tensor forward(const torch::Tensor& images);

 private:
  CropRandomizer crop_{nullptr};  // null when settings.crop is false
  ResNet18Gn backbone_{nullptr};
  SpatialSoftmax pool_{nullptr};
  torch::nn::Linear linear_{nullptr};
};
TORCH_MODULE(RgbEncoder);

class ObsEncoderImpl : public torch::nn::Module {
 public:
  /// keys: every observation key the policy conditions on (any order; sorted by name here);
  /// n_obs_steps: To. Throws ConfigError for no keys, duplicate names, bad shapes, names that
  /// cannot name a module (containing '.'), or a crop larger than an image.
  /// Children: "rgb" (a ModuleDict of RgbEncoder by key name), absent without cameras.
  ObsEncoderImpl(std::vector<ObsKeySpec> keys, int64_t n_obs_steps,
                 const ObsEncoderSettings& settings);

  /// obs: key -> normalized observation, low-dim [B, To, D...], rgb [B, To, C, H, W] float;
  /// keys not in the spec are ignored. Returns the global conditioning [B, To * F] (time-major).
  /// Throws hcp::Error for a missing key or a wrong shape.
  torch::Tensor forward(const std::map<std::string, torch::Tensor>& obs);

  int64_t n_obs_steps() const { return n_obs_steps_; }
  int64_t feature_dim_per_step() const { return step_dim_; }       ///< F
  int64_t output_dim() const { return n_obs_steps_ * step_dim_; }  ///< To * F
  /// The keys in feature order: rgb by name, then low-dim by name.
  const std::vector<ObsKeySpec>& keys() const { return keys_; }

 private:
  std::vector<ObsKeySpec> keys_;          // feature order
  std::vector<RgbEncoder> rgb_encoders_;  // one per rgb key, in keys_ order
  int64_t n_obs_steps_;
  int64_t step_dim_ = 0;
};
TORCH_MODULE(ObsEncoder);

}  // namespace hcp::models
