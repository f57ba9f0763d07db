// The `policy:` and `sampler:` sections of an experiment.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "hcp/core/error.h"
#include "hcp/core/settings_io.h"
#include "hcp/diffusion/noise_schedule_settings.h"
#include "hcp/models/obs_encoder_settings.h"
#include "hcp/models/unet_settings.h"

namespace hcp::policy {

/// DP's shape_meta: what the policy sees and emits. Empty / 0 = taken from the dataset.
struct ShapeMetaSettings {
  std::int64_t action_dim = 0;                          ///< Da; 0 = from the dataset
  std::map<std::string, std::vector<std::int64_t>> obs;  ///< per-step shape: [D] low-dim, [C,H,W] rgb
};

template <class V>
void visit_fields(V& v, ShapeMetaSettings& s) {
  v.field("action_dim", s.action_dim, Rule().min(0));
  v.field("obs", s.obs);
}

struct DiffusionPolicySettings {
  std::int64_t horizon = 16;        ///< T: predicted action steps
  std::int64_t n_obs_steps = 2;     ///< To: observation steps in
  std::int64_t n_action_steps = 8;  ///< Ta: executed action steps out
  ShapeMetaSettings shape_meta;     ///< observation / action shapes (default: from the dataset)
  models::UnetSettings unet;        ///< the denoiser (DESIGN §4)
  models::ObsEncoderSettings encoder;               ///< image encoders (unused for low-dim)
  diffusion::NoiseScheduleSettings noise_scheduler; ///< the teacher's DDPM (DESIGN §5)
};

template <class V>
void visit_fields(V& v, DiffusionPolicySettings& s) {
  v.field("horizon", s.horizon, Rule().min(1));
  v.field("n_obs_steps", s.n_obs_steps, Rule().min(1));
  v.field("n_action_steps", s.n_action_steps, Rule().min(1));
  v.section("shape_meta", s.shape_meta);
  v.section("unet", s.unet);
  v.section("encoder", s.encoder);
  v.section("noise_scheduler", s.noise_scheduler);
}

/// sampler.prefix_steps: N_s ancestral teacher steps before the jump, or `auto`: the prefix of the
/// switch time t_s* that the switch_time stage of `hcp run` selects (hcp/switch, DESIGN §7).
struct PrefixSteps {
  std::int64_t steps = 25;  ///< N_s when not automatic
  bool automatic = false;   ///< `auto`: to be replaced by the selected N_s before sampling

  /// N_s; throws ConfigError naming `where` for `auto`, which only `hcp run` resolves.
  std::int64_t resolved(const std::string& where) const {
    if (automatic) {
      throw ConfigError(where + ": prefix_steps: auto is the switch time that `hcp run` selects "
                        "(its switch_time stage); elsewhere give a number (`hcp switch-time` "
                        "prints the one it selects)");
    }
    return steps;
  }
};

/// How actions are sampled: the teacher's chains and the HCP family (DESIGN §5-6). The type is
/// looked up in the sampler registry (hcp/policy/sampler.h), which rejects unknown names.
struct SamplerSettings {
  std::string type = "ddpm";  ///< ddpm | ddim | hcp | consistency | hcp_chain
  std::int64_t num_inference_steps = 0;  ///< N <= K steps of the teacher's chain; 0 = K
  double eta = 0.0;                      ///< ddim only: 0 = deterministic, 1 = DDPM-like noise
  PrefixSteps prefix_steps;  ///< hcp, hcp_chain: N_s ancestral teacher steps before the jump, or auto
  std::vector<std::int64_t> chain_times;  ///< hcp_chain: grid timesteps below t_s, descending, re-noised to and jumped from after the first jump
  double gamma = 1.0;  ///< hcp_chain: CTM's gamma, the share of fresh noise in each re-noising (1 = CM multistep, 0 = deterministic)
};

template <class V>
void visit_fields(V& v, SamplerSettings& s) {
  v.field("type", s.type);
  v.field("num_inference_steps", s.num_inference_steps, Rule().min(0));
  v.field("eta", s.eta, Rule().min(0).max(1));
  v.field("prefix_steps", s.prefix_steps);
  v.field("chain_times", s.chain_times);
  v.field("gamma", s.gamma, Rule().min(0).max(1));
}

}  // namespace hcp::policy

namespace hcp {

template <>
struct Codec<policy::PrefixSteps> {
  static bool decode(const YAML::Node& node, policy::PrefixSteps& out, std::string& expected) {
    expected = "a number of steps >= 0, or auto";
    if (node && node.IsScalar() && node.Scalar() == "auto") {
      out.automatic = true;
      return true;
    }
    std::int64_t v = 0;
    if (!detail::decode_int64(node, v) || v < 0) return false;
    out.steps = v;
    out.automatic = false;
    return true;
  }
  static YAML::Node encode(const policy::PrefixSteps& value) {
    return value.automatic ? YAML::Node(std::string("auto")) : YAML::Node(value.steps);
  }
};

}  // namespace hcp
