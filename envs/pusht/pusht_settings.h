// The `env.pusht:` section: Push-T's simulation, observations and scripted expert. Every default
// is Diffusion Policy's (env/pusht/pusht_env.py; docs/envs_pusht.md). No Box2D needed: this
// header is compiled in every build.
#pragma once

#include <string>

#include "envs/pusht/pusht_expert_settings.h"
#include "hcp/core/settings_io.h"

namespace hcp::envs::pusht {

struct PushTSettings {
  int max_steps = 300;             ///< control steps per episode (DP's max_episode_steps)
  int sim_hz = 100;                ///< physics steps per second (DP sim_hz)
  int control_hz = 10;             ///< actions per second (DP control_hz)
  double k_p = 100.0;              ///< PD gain on the agent's position error (DP k_p)
  double k_v = 20.0;               ///< PD gain on the agent's velocity (DP k_v)
  double success_threshold = 0.95; ///< coverage above which the episode succeeds (DP)
  /// Which observation keys step() returns besides "state" (always there: the labeller and the
  /// rollout records read it): "state" = only state [5]; "keypoints" = + keypoints [20];
  /// "image" = + image [3, H, W] and agent_pos [2]; "all" = every key (what collect writes).
  std::string obs = "all";
  int image_size = 96;             ///< px, side of the image observation (DP: 96)
  int render_size = 512;           ///< px, side of render() (figures and videos)
  PushTExpertSettings expert;      ///< the scripted demonstrator
};

template <class V>
void visit_fields(V& v, PushTSettings& s) {
  v.field("max_steps", s.max_steps, Rule().min(1).max(100000));
  v.field("sim_hz", s.sim_hz, Rule().min(1).max(10000));
  v.field("control_hz", s.control_hz, Rule().min(1).max(1000));
  v.field("k_p", s.k_p, Rule().min(0).max(10000));
  v.field("k_v", s.k_v, Rule().min(0).max(10000));
  v.field("success_threshold", s.success_threshold, Rule().min(0).max(1));
  v.field("obs", s.obs, Rule().one_of({"state", "keypoints", "image", "all"}));
  v.field("image_size", s.image_size, Rule().min(8).max(1024));
  v.field("render_size", s.render_size, Rule().min(32).max(4096));
  v.section("expert", s.expert);
}

}  // namespace hcp::envs::pusht
