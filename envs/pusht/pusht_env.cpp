#include "envs/pusht/pusht_env.h"

#include <algorithm>
#include <cmath>

#ifdef HCP_WITH_OPENCV
#include "envs/pusht/pusht_render.h"
#endif
#include "envs/pusht/pusht_state_obs.h"
#include "hcp/core/error.h"
#include "hcp/core/seeding.h"

namespace hcp::envs::pusht {
namespace {

// Uniform integer in [lo, hi] (DP's RandomState.randint(lo, hi + 1)).
int uniform_int(std::mt19937_64& rng, int lo, int hi) {
  return lo + static_cast<int>(unit_uniform(rng) * (hi - lo + 1));
}

// Standard normal (Box-Muller on portable uniforms).
double normal(std::mt19937_64& rng) {
  const double u1 = 1.0 - unit_uniform(rng);  // (0, 1]
  const double u2 = unit_uniform(rng);
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * kPi * u2);
}

task::ObsArray array(std::vector<std::int64_t> shape, std::vector<float> data) {
  task::ObsArray a;
  a.shape = std::move(shape);
  a.data = std::move(data);
  return a;
}

StateObs state_of(const task::Observation& obs) {
  const auto it = obs.find("state");
  if (it == obs.end()) throw Error("pusht: the observation has no 'state'");
  return read_state_obs(it->second.data, "pusht");
}

}  // namespace

SimState draw_initial_state(std::uint64_t seed) {
  std::mt19937_64 rng = make_rng(seed, "pusht/reset");
  SimState s;
  s.agent = {static_cast<double>(uniform_int(rng, 50, 450)),
             static_cast<double>(uniform_int(rng, 50, 450))};
  s.block.x = uniform_int(rng, 100, 400);
  s.block.y = uniform_int(rng, 100, 400);
  s.block.angle = normal(rng) * 2.0 * kPi - kPi;
  return s;
}

PushTEnv::PushTEnv(const PushTSettings& settings) : settings_(settings), sim_(settings) {
  const std::string& o = settings.obs;
  if (o != "state" && o != "keypoints" && o != "image" && o != "all") {
    throw ConfigError("env.pusht.obs: expected state, keypoints, image or all, got '" + o + "'");
  }
  with_keypoints_ = o == "keypoints" || o == "all";
  with_image_ = o == "image" || o == "all";
#ifndef HCP_WITH_OPENCV
  if (with_image_) {
    throw ConfigError(
        "env.pusht.obs: image observations need OpenCV (this build has "
        "HCP_WITH_OPENCV=OFF); use obs: state or keypoints");
  }
#endif
}

std::vector<task::ArraySpec> PushTEnv::observation_spec() const {
  const double w = kWorkspaceSize;
  std::vector<task::ArraySpec> spec{
      {"state", {kStateSize}, {0, 0, 0, 0, -1, -1}, {w, w, w, w, 1, 1}}};
  if (with_keypoints_) spec.push_back({"keypoints", {20}, {}, {}});
  if (with_image_) {
    const std::int64_t s = settings_.image_size;
    spec.push_back({"image", {3, s, s}, {}, {}});
    spec.push_back({"agent_pos", {2}, {0, 0}, {w, w}});
  }
  return spec;
}

task::ArraySpec PushTEnv::action_spec() const {
  return {"action", {2}, {0.0, 0.0}, {kWorkspaceSize, kWorkspaceSize}};
}

std::map<std::string, task::ObsDescription> PushTEnv::describe_observations() const {
  std::map<std::string, task::ObsDescription> d;
  d["state"].elements = {"agent_x", "agent_y",         "block_x",
                         "block_y", "cos_block_angle", "sin_block_angle"};
  d["keypoints"].text = "9 block keypoints (x, y), then agent x, y (px)";
  d["image"].text = "RGB, uint8 [H, W, 3]";
  d["agent_pos"].elements = {"agent_x", "agent_y"};
  return d;
}

std::string PushTEnv::describe_action() const {
  return "the target of the agent's PD controller (px); the last row's is the agent's own "
         "position";
}

double PushTEnv::coverage() const { return pusht::coverage(sim_.state().block, goal_pose()); }

task::Observation PushTEnv::observation() const {
  const SimState s = sim_.state();
  const auto f = [](double v) { return static_cast<float>(v); };
  task::Observation obs;
  obs["state"] = array({kStateSize}, state_obs_values(s.agent, s.block));
  if (with_keypoints_) {
    std::vector<float> kp;
    kp.reserve(20);
    for (const Point2& p : keypoints_local()) {
      const Point2 w = to_world(s.block, p);
      kp.push_back(f(w.x));
      kp.push_back(f(w.y));
    }
    kp.push_back(f(s.agent.x));
    kp.push_back(f(s.agent.y));
    obs["keypoints"] = array({20}, std::move(kp));
  }
#ifdef HCP_WITH_OPENCV
  if (with_image_) {
    const std::int64_t size = settings_.image_size;
    task::ObsArray image;
    image.shape = {3, size, size};
    render_observation({s.block, s.agent, goal_pose(), {}}, settings_.image_size, image.data);
    obs["image"] = std::move(image);
    obs["agent_pos"] = array({2}, {f(s.agent.x), f(s.agent.y)});
  }
#endif
  return obs;
}

task::Observation PushTEnv::start_episode(const SimState& state) {
  sim_.set_state(state);
  sim_.physics_step(state.agent);  // DP's _set_state: one step to let the state take effect
  steps_ = 0;
  started_ = true;
  done_ = false;
  trace_.clear();
  trace_.push_back(sim_.state().agent);
  return observation();
}

task::Observation PushTEnv::reset(std::uint64_t seed) {
  return start_episode(draw_initial_state(seed));
}

std::optional<task::Observation> PushTEnv::reset_to(std::uint64_t,
                                                    const task::Observation& initial) {
  const StateObs v = state_of(initial);
  if (!std::isfinite(v.agent.x) || !std::isfinite(v.agent.y) || !std::isfinite(v.block.x) ||
      !std::isfinite(v.block.y) || !std::isfinite(v.block.angle)) {
    throw Error("pusht: 'state' of the initial observation is not finite");
  }
  SimState s;
  s.agent = v.agent;
  s.block = v.block;
  return start_episode(s);
}

task::StepResult PushTEnv::step(const std::vector<float>& action) {
  if (!started_) throw Error("pusht: step() before reset()");
  if (done_) throw Error("pusht: step() after the episode ended");
  if (action.size() != 2) {
    throw Error("pusht: an action has 2 values (target x, y), got " +
                std::to_string(action.size()));
  }
  if (!std::isfinite(action[0]) || !std::isfinite(action[1])) {
    throw Error("pusht: the action is not finite");
  }
  const Point2 target{std::clamp<double>(action[0], 0.0, kWorkspaceSize),
                      std::clamp<double>(action[1], 0.0, kWorkspaceSize)};
  sim_.control_step(target);
  ++steps_;
  trace_.push_back(sim_.state().agent);

  task::StepResult result;
  const double cov = coverage();
  result.obs = observation();
  result.reward = std::clamp(cov / settings_.success_threshold, 0.0, 1.0);
  result.success = cov > settings_.success_threshold;
  const bool timeout = !result.success && steps_ >= settings_.max_steps;
  result.done = result.success || timeout;
  result.info["coverage"] = cov;
  result.info["timeout"] = timeout ? 1.0 : 0.0;
  done_ = result.done;
  return result;
}

std::map<std::string, double> PushTEnv::state_error(const task::Observation& a,
                                                    const task::Observation& b) const {
  const StateObs x = state_of(a), y = state_of(b);
  return {{"block_position_px", std::hypot(x.block.x - y.block.x, x.block.y - y.block.y)},
          {"block_angle_rad", std::abs(wrap_angle(x.block.angle - y.block.angle))},
          {"agent_position_px", std::hypot(x.agent.x - y.agent.x, x.agent.y - y.agent.y)}};
}

std::map<std::string, double> PushTEnv::state_info(const task::Observation& obs) const {
  const double cov = pusht::coverage(state_of(obs).block, goal_pose());
  return {{"coverage", cov}, {"reward", std::clamp(cov / settings_.success_threshold, 0.0, 1.0)}};
}

std::vector<float> PushTEnv::idle_action(const task::Observation& obs) const {
  const StateObs s = state_of(obs);
  return {static_cast<float>(s.agent.x), static_cast<float>(s.agent.y)};
}

#ifdef HCP_WITH_OPENCV
task::Image PushTEnv::render() const {
  const SimState s = sim_.state();
  return render_scene({s.block, s.agent, goal_pose(), trace_}, settings_.render_size);
}

task::Image PushTEnv::render_paths(const std::vector<task::Path2>& paths,
                                   const std::vector<int>& groups, int size_px) const {
  return render_pusht_paths(paths, groups, size_px);
}
#else
task::Image PushTEnv::render() const {
  throw Error("pusht: rendering needs OpenCV (this build has HCP_WITH_OPENCV=OFF)");
}

task::Image PushTEnv::render_paths(const std::vector<task::Path2>&, const std::vector<int>&,
                                   int) const {
  throw Error("pusht: rendering needs OpenCV (this build has HCP_WITH_OPENCV=OFF)");
}
#endif

}  // namespace hcp::envs::pusht
