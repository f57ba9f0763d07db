#include "envs/avoiding/avoiding_env.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "envs/avoiding/avoiding_geometry.h"
#ifdef HCP_WITH_OPENCV
#include "envs/avoiding/avoiding_render.h"
#endif
#include "hcp/core/error.h"
#include "hcp/core/seeding.h"

namespace hcp::envs::avoiding {
namespace {

constexpr const char* kStateKey = "state";

// Uniform in [-1, 1) from the top 53 bits: the same on every standard library (the
// distributions of <random> are implementation-defined).
double symmetric_unit(std::mt19937_64& rng) {
  return unit_uniform(rng) * 2.0 - 1.0;
}

int geom_id(const mjModel& model, const char* name) {
  const int id = mj_name2id(&model, mjOBJ_GEOM, name);
  if (id < 0) throw Error(std::string("MuJoCo: the Avoiding scene has no geom '") + name + "'");
  return id;
}

}  // namespace

AvoidingEnv::AvoidingEnv(const AvoidingSettings& settings)
    : settings_(settings), model_(load_avoiding_model(settings)), data_(make_data(*model_)) {
  rod_geom_ = geom_id(*model_, "rod");
  for (const Cylinder& c : kCylinders) cylinder_geoms_.push_back(geom_id(*model_, c.name));
  HCP_CHECK(model_->nq == 2 && model_->nv == 2 && model_->nu == 2,
            "unexpected Avoiding model: nq " << model_->nq << " nu " << model_->nu);
}

std::vector<task::ArraySpec> AvoidingEnv::observation_spec() const {
  return {{kStateKey,
           {4},
           {kWorkspaceMin.x, kWorkspaceMin.y, kWorkspaceMin.x, kWorkspaceMin.y},
           {kWorkspaceMax.x, kWorkspaceMax.y, kWorkspaceMax.x, kWorkspaceMax.y}}};
}

task::ArraySpec AvoidingEnv::action_spec() const {
  const double d = settings_.max_delta;
  return {"action", {2}, {-d, -d}, {d, d}};
}

std::map<std::string, task::ObsDescription> AvoidingEnv::describe_observations() const {
  task::ObsDescription state;
  state.elements = {"des_x", "des_y", "c_x", "c_y"};
  return {{kStateKey, state}};
}

std::string AvoidingEnv::describe_action() const {
  return "the change of the commanded position applied at each step; 0 at the last row";
}

task::Point2 AvoidingEnv::measured() const { return {data_->qpos[0], data_->qpos[1]}; }

task::Observation AvoidingEnv::observation() const {
  const task::Point2 c = measured();
  task::ObsArray state;
  state.shape = {4};
  state.data = {static_cast<float>(des_.x), static_cast<float>(des_.y), static_cast<float>(c.x),
                static_cast<float>(c.y)};
  return {{kStateKey, std::move(state)}};
}

task::Observation AvoidingEnv::start_episode(task::Point2 des, task::Point2 c) {
  mj_resetData(model_.get(), data_.get());
  data_->qpos[0] = c.x;
  data_->qpos[1] = c.y;
  des_ = des;
  target_ = des;
  data_->ctrl[0] = target_.x;
  data_->ctrl[1] = target_.y;
  mj_forward(model_.get(), data_.get());
  steps_ = 0;
  started_ = true;
  done_ = false;
  trace_.assign(1, c);
  return observation();
}

task::Observation AvoidingEnv::reset(std::uint64_t seed) {
  task::Point2 start = kStart;
  if (settings_.start_noise > 0) {
    std::mt19937_64 rng = make_rng(seed, "avoiding/start");
    start.x += settings_.start_noise * symmetric_unit(rng);
    start.y += settings_.start_noise * symmetric_unit(rng);
  }
  return start_episode(start, start);
}

std::optional<task::Observation> AvoidingEnv::reset_to(std::uint64_t /*seed*/,
                                                      const task::Observation& initial) {
  const auto it = initial.find(kStateKey);
  if (it == initial.end()) throw Error("avoiding: the initial observation has no 'state' key");
  const std::vector<float>& s = it->second.data;
  if (s.size() != 4) {
    throw Error("avoiding: the initial 'state' has " + std::to_string(s.size()) +
                " values, expected 4 (des_x, des_y, c_x, c_y)");
  }
  for (float v : s) {
    if (!std::isfinite(v)) throw Error("avoiding: the initial 'state' holds a NaN or Inf");
  }
  return start_episode({s[0], s[1]}, {s[2], s[3]});
}

bool AvoidingEnv::rod_touches_cylinder(const mjData& data) const {
  for (int i = 0; i < data.ncon; ++i) {
    const mjContact& contact = data.contact[i];
    const int other = contact.geom1 == rod_geom_ ? contact.geom2
                      : contact.geom2 == rod_geom_ ? contact.geom1
                                                   : -1;
    if (other >= 0 &&
        std::find(cylinder_geoms_.begin(), cylinder_geoms_.end(), other) != cylinder_geoms_.end()) {
      return true;
    }
  }
  return false;
}

task::StepResult AvoidingEnv::step(const std::vector<float>& action) {
  if (!started_) throw Error("avoiding: step() before reset()");
  if (done_) throw Error("avoiding: step() after the episode ended; call reset()");
  if (action.size() != 2) {
    throw Error("avoiding: an action has 2 values (dx, dy), got " + std::to_string(action.size()));
  }
  if (!std::isfinite(action[0]) || !std::isfinite(action[1])) {
    throw Error("avoiding: the action holds a NaN or Inf");
  }
  const double d = settings_.max_delta;
  const task::Point2 next{
      std::clamp(des_.x + std::clamp<double>(action[0], -d, d), kWorkspaceMin.x, kWorkspaceMax.x),
      std::clamp(des_.y + std::clamp<double>(action[1], -d, d), kWorkspaceMin.y, kWorkspaceMax.y)};
  // Without delay the actuators track the new command during this step (D3IL's gym env); with
  // a delay of one step they still track the previous one (target_).
  if (settings_.controller.command_delay == 0) target_ = next;
  data_->ctrl[0] = target_.x;
  data_->ctrl[1] = target_.y;

  bool collision = false;
  for (int k = 0; k < settings_.substeps && !collision; ++k) {
    mj_step(model_.get(), data_.get());  // its contacts are those of the state before the step
    collision = rod_touches_cylinder(*data_);
  }
  if (!collision) {
    mj_fwdPosition(model_.get(), data_.get());  // contacts of the state the step ends in
    collision = rod_touches_cylinder(*data_);
  }
  des_ = next;
  target_ = next;
  ++steps_;
  const task::Point2 c = measured();
  trace_.push_back(c);

  task::StepResult result;
  result.success = !collision && c.y > kFinishY;
  const bool timeout = !collision && !result.success && steps_ >= settings_.max_steps;
  result.done = collision || result.success || timeout;
  result.reward = result.success ? 1.0 : 0.0;
  result.info["collision"] = collision ? 1.0 : 0.0;
  result.info["timeout"] = timeout ? 1.0 : 0.0;
  result.info["lag"] = std::hypot(des_.x - c.x, des_.y - c.y);
  result.obs = observation();
  done_ = result.done;
  return result;
}

bool AvoidingEnv::collides_at(task::Point2 c) const {
  if (!probe_) probe_ = make_data(*model_);
  mj_resetData(model_.get(), probe_.get());
  probe_->qpos[0] = c.x;
  probe_->qpos[1] = c.y;
  mj_fwdPosition(model_.get(), probe_.get());
  return rod_touches_cylinder(*probe_);
}

#ifdef HCP_WITH_OPENCV
task::Image AvoidingEnv::render() const {
  SceneDrawing drawing;
  drawing.trace = trace_;
  drawing.commanded = des_;
  drawing.measured = measured();
  return render_scene(drawing, settings_.render_size);
}

task::Image AvoidingEnv::render_paths(const std::vector<task::Path2>& paths,
                                     const std::vector<int>& groups, int size_px) const {
  return render_avoiding_paths(paths, groups, size_px);
}
#else
task::Image AvoidingEnv::render() const {
  throw Error("avoiding: rendering needs OpenCV (this build has HCP_WITH_OPENCV=OFF)");
}

task::Image AvoidingEnv::render_paths(const std::vector<task::Path2>&, const std::vector<int>&,
                                     int) const {
  throw Error("avoiding: rendering needs OpenCV (this build has HCP_WITH_OPENCV=OFF)");
}
#endif

}  // namespace hcp::envs::avoiding
