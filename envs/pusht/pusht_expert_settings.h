// The `env.pusht.expert:` section: the scripted demonstrator of envs/pusht/pusht_expert.h.
// No Box2D needed: this header is compiled in every build.
#pragma once

#include "hcp/core/settings_io.h"

namespace hcp::envs::pusht {

struct PushTExpertSettings {
  double contact_spacing = 8.0;   ///< px between candidate contact points along the T's outline
  int num_depths = 5;             ///< candidate push depths per contact point, geometric ...
  double min_depth = 0.5;         ///< px, ... from this (how far past touching the agent is sent)
  double depth_per_error = 1.5;   ///< ... to this times the pose error (px), ...
  double max_depth = 40.0;        ///< px, ... at most this
  int push_steps = 5;             ///< control steps of one push (the model's horizon per candidate)
  double pre_push_gap = 4.0;      ///< px between the agent's circle and the T at the pre-push point
  double travel_gap = 2.0;        ///< px, least predicted gap to the T while travelling
  double orbit_clearance = 14.0;  ///< px, gap of the orbit circle to the T's farthest point
  double orbit_step = 0.6;        ///< rad, how far ahead along the orbit the travel target lies
  double travel_weight = 1e-4;    ///< score per px of travel, in units of the current pose error
  double min_first_sweep = 0.4;   ///< rad, least sweep in the requested direction before touching
  double arrive_tol = 2.0;        ///< px from the pre-push point at which the push starts
};

template <class V>
void visit_fields(V& v, PushTExpertSettings& s) {
  v.field("contact_spacing", s.contact_spacing, Rule().min(2).max(60));
  v.field("num_depths", s.num_depths, Rule().min(2).max(20));
  v.field("min_depth", s.min_depth, Rule().min(0.1).max(100));
  v.field("depth_per_error", s.depth_per_error, Rule().min(0.1).max(10));
  v.field("max_depth", s.max_depth, Rule().min(0.1).max(200));
  v.field("push_steps", s.push_steps, Rule().min(1).max(30));
  v.field("pre_push_gap", s.pre_push_gap, Rule().min(0.5).max(30));
  v.field("travel_gap", s.travel_gap, Rule().min(0).max(30));
  v.field("orbit_clearance", s.orbit_clearance, Rule().min(0).max(100));
  v.field("orbit_step", s.orbit_step, Rule().min(0.05).max(1.5));
  v.field("travel_weight", s.travel_weight, Rule().min(0).max(1));
  v.field("min_first_sweep", s.min_first_sweep, Rule().min(0).max(3));
  v.field("arrive_tol", s.arrive_tol, Rule().min(0.2).max(20));
}

}  // namespace hcp::envs::pusht
