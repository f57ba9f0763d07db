// The task side's interfaces (docs/architecture.md, docs/evaluation.md): an Env simulates one
// episode at a time, an Expert drives it to produce demonstrations, a ModeLabeller names the
// solution family of an episode. Methods (policies, samplers, trainers) never see these; the
// rollout runner (hcp/eval) and the data collection commands connect the two sides.
//
// No torch and no OpenCV here: observations are flat float arrays with a shape, images are
// plain RGB buffers. Every concrete env lives in envs/<name>/ with its registration function
// (envs/<name>/register_<name>.cpp), which envs/env_registry.cpp calls.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace hcp::task {

/// One observation key: row-major values of `shape`. Low-dim keys have shape [D]; images have
/// shape [C, H, W] with values in [0, 1] (the Policy contract, hcp/policy/policy.h).
struct ObsArray {
  std::vector<std::int64_t> shape;
  std::vector<float> data;
};

/// One observation of every key the env provides.
using Observation = std::map<std::string, ObsArray>;

/// Shape and bounds of an observation key or of the action.
struct ArraySpec {
  std::string name;
  std::vector<std::int64_t> shape;
  std::vector<double> low;   ///< per element; empty when unbounded
  std::vector<double> high;  ///< per element; empty when unbounded
};

/// What the values of one observation key mean, as a data set records it (`hcp collect` writes
/// these into env_args "obs"): the name of every element in order, or one line of text where
/// names per element would not help (images, keypoint lists). Exactly one of the two is set.
struct ObsDescription {
  std::vector<std::string> elements;  ///< one name per value of the key, e.g. des_x, des_y
  std::string text;                   ///< e.g. "RGB, uint8 [H, W, 3]" (the stored layout)
};

struct StepResult {
  Observation obs;
  double reward = 0.0;
  bool done = false;                   ///< the episode is over (success, failure or the step limit)
  bool success = false;                ///< the task was solved on this step
  std::map<std::string, double> info;  ///< env-specific facts, e.g. "collision" = 1
};

/// A top-down RGB image, row-major [height, width, 3].
struct Image {
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> rgb;
  /// No pixels: what an env without a renderer returns ("not drawn"); no figure or video is
  /// written of it.
  bool empty() const { return width <= 0 || height <= 0; }
};

/// A point in the env's world coordinates (metres for Avoiding, pixels for Push-T).
struct Point2 {
  double x = 0.0;
  double y = 0.0;
};
using Path2 = std::vector<Point2>;

class Env {
 public:
  virtual ~Env() = default;

  virtual std::string name() const = 0;
  virtual std::vector<ArraySpec> observation_spec() const = 0;
  virtual ArraySpec action_spec() const = 0;
  /// Step limit of one episode.
  virtual int max_steps() const = 0;
  /// What each observation key means: every key observation_spec() can hold, also those the
  /// settings switch off (so that a data set's record does not depend on them). The default
  /// describes nothing.
  virtual std::map<std::string, ObsDescription> describe_observations() const { return {}; }
  /// What an action means, in one line, for the same record, the last row's (idle_action())
  /// included. Empty (the default): not described.
  virtual std::string describe_action() const { return {}; }

  /// Starts a new episode. The same seed and the same actions give the identical trajectory.
  virtual Observation reset(std::uint64_t seed) = 0;
  /// Starts a new episode in the state that `initial` describes (e.g. the first observation of a
  /// recorded episode, to replay its actions). Envs that cannot be put into such a state return
  /// nullopt (the default).
  virtual std::optional<Observation> reset_to(std::uint64_t seed, const Observation& initial) {
    (void)seed;
    (void)initial;
    return std::nullopt;
  }
  /// The action that holds the state `obs` shows (a zero change of the command, or the agent's
  /// own position as its target): what a dataset stores as the action of the final observation
  /// row. The default is all zeros.
  virtual std::vector<float> idle_action(const Observation& obs) const {
    (void)obs;
    std::int64_t n = 1;
    for (std::int64_t d : action_spec().shape) n *= d;
    return std::vector<float>(static_cast<std::size_t>(n), 0.0f);
  }
  /// Whether the step reward is a graded score whose maximum over an episode is worth reporting
  /// beside success: Push-T's clip(coverage / 0.95, 0, 1), whose mean over episodes of that
  /// maximum is Diffusion Policy's mean_score (the tables' Score, docs/evaluation.md). false (the
  /// default): the reward only restates success.
  virtual bool reward_is_score() const { return false; }
  /// Named differences between two observations of the same task, e.g. a replayed state and the
  /// recorded one (`hcp replay`): Push-T gives block_position_px, block_angle_rad and
  /// agent_position_px. Empty (the default): not compared.
  virtual std::map<std::string, double> state_error(const Observation& a,
                                                    const Observation& b) const {
    (void)a;
    (void)b;
    return {};
  }
  /// Facts of the state that `obs` shows, read from the observation alone (as step() would
  /// report them there): Push-T gives coverage and reward. Empty (the default): none.
  virtual std::map<std::string, double> state_info(const Observation& obs) const {
    (void)obs;
    return {};
  }
  /// Applies one action (action_spec().shape elements). Calling step() after done is an error.
  virtual StepResult step(const std::vector<float>& action) = 0;

  // Drawing is optional: an env without a renderer keeps these defaults, and its evaluations,
  // collections and replays then write no videos and no figures ("not drawn").

  /// The current state seen from above, with the path travelled so far. The default is an
  /// empty image: not drawn.
  virtual Image render() const { return {}; }
  /// The path of the episode so far (the point figures draw, e.g. the end effector). The
  /// default is no path.
  virtual Path2 trace() const { return {}; }
  /// The empty scene with `paths` drawn over it, path i in the colour of `groups[i]` (e.g. its
  /// mode; -1 = grey). Used for the figure of all rollouts of an evaluation. The default is an
  /// empty image: not drawn.
  virtual Image render_paths(const std::vector<Path2>& paths, const std::vector<int>& groups,
                             int size_px) const {
    (void)paths;
    (void)groups;
    (void)size_px;
    return {};
  }
};

/// A scripted demonstrator. It acts on the observations the env returns, like a policy.
class Expert {
 public:
  virtual ~Expert() = default;
  /// Prepares a new episode; `mode` asks for a solution family (nullopt = drawn from the seed).
  virtual void reset(std::uint64_t seed, std::optional<int> mode) = 0;
  /// The action for the current observation.
  virtual std::vector<float> act(const Observation& obs) = 0;
  /// The mode chosen by the last reset().
  virtual int mode() const = 0;
};

/// The solution family of an episode, from its observations.
struct ModeLabel {
  int mode = -1;             ///< 0..num_modes()-1, or -1 when the episode has none
  std::vector<int> choices;  ///< the per-decision choices the mode is made of
  std::string name;          ///< human-readable, e.g. "R1-L R2-mid R3-2"
};

class ModeLabeller {
 public:
  virtual ~ModeLabeller() = default;
  virtual int num_modes() const = 0;
  /// `observations[k]` is the observation before step k (and the final one last).
  virtual ModeLabel label(const std::vector<Observation>& observations) const = 0;
};

/// The labeller of an env that registers none (envs/env_registry.h): every episode is mode 0 of
/// one, so the diversity metrics are 0 and success is the only figure that varies.
class OneModeLabeller : public ModeLabeller {
 public:
  int num_modes() const override { return 1; }
  ModeLabel label(const std::vector<Observation>& observations) const override {
    (void)observations;
    return {0, {0}, "one mode"};
  }
};

}  // namespace hcp::task
