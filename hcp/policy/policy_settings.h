// The `policy:` and `sampler:` sections of an experiment.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "hcp/core/error.h"
#include "hcp/core/settings_io.h"
#include "hcp/core/typed_sections.h"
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
  models::UnetSettings unet;        ///< the denoiser (docs/teacher.md)
  models::ObsEncoderSettings encoder;               ///< image encoders (unused for low-dim)
  diffusion::NoiseScheduleSettings noise_scheduler; ///< the teacher's DDPM (docs/teacher.md)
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
/// switch time t_s* that the switch_time stage of `hcp run` selects (hcp/switching,
/// docs/switch_time.md).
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

/// How actions are sampled: the teacher's chains and the HCP family (docs/method.md). The type
/// is looked up in the sampler registry (hcp/policy/sampler.h): it rejects unknown names, and
/// reads and writes each type's own section (`sections`: sampler.ddim.eta,
/// sampler.hcp_chain.chain_times), as the env registry does the env.<type> sections.
struct SamplerSettings {
  std::string type = "ddpm";             ///< a registered sampler type (`hcp export --help`)
  std::int64_t num_inference_steps = 0;  ///< N <= K steps of the teacher's chain; 0 = K
  PrefixSteps prefix_steps;              ///< N_s ancestral teacher steps before the switch, or auto
  /// -1: off. Otherwise a jump (or hcp_ode / hcp_denoise's hand-over) from a switch time above
  /// this grid index starts here instead, after the affine relabel of the top of the ODE
  /// (hcp/diffusion/affine_relabel.h); switch times at or below it are unchanged.
  std::int64_t relabel_to = -1;
  TypedSections sections;  ///< sampler.<type>: each type's own keys (its Options)
};

/// The keys every sampler type reads.
template <class V>
void visit_common_fields(V& v, SamplerSettings& s) {
  v.field("type", s.type);
  v.field("num_inference_steps", s.num_inference_steps, Rule().min(0));
  v.field("prefix_steps", s.prefix_steps);
  v.field("relabel_to", s.relabel_to, Rule().min(-1));
}

/// The sections of the registered types (the registry's, hcp/policy/sampler.h); reading also
/// checks that sampler.type is registered.
void visit_sampler_sections(SettingsReader& reader, SamplerSettings& settings);
void visit_sampler_sections(SettingsWriter& writer, SamplerSettings& settings);

template <class V>
void visit_fields(V& v, SamplerSettings& s) {
  visit_common_fields(v, s);
  visit_sampler_sections(v, s);  // after type: its own section is the one named first
}

/// What a stage that samples with `sampler` reads of it, as YAML text: the common keys and the
/// fields of sampler.type's own section alone, written beside them. The stage keys of `hcp run`
/// (hcp/experiment/stage_key.h) are built from it, so another type's section leaves them
/// unchanged; writing the fields flat keeps the key text that cached stages are named by.
std::string sampler_key_yaml(const SamplerSettings& sampler);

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
