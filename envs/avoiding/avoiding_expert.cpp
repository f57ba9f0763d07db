#include "envs/avoiding/avoiding_expert.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "envs/avoiding/avoiding_geometry.h"
#include "envs/avoiding/avoiding_modes.h"
#include "hcp/core/error.h"
#include "hcp/core/seeding.h"

namespace hcp::envs::avoiding {
namespace {

constexpr int kMaxAttempts = 200;
constexpr int kChaikinIterations = 4;
constexpr double kSpacing = 0.002;     // m between points of the dense path
constexpr double kTurnSlowdown = 0.04; // m: speed / (1 + this * curvature [1/m])
constexpr double kTurnLookahead = 0.05; // m of path ahead whose sharpest turn sets the speed
constexpr double kLagSlowdown = 0.5;   // speed factor while the lag exceeds max_lag
constexpr double kSpeedStep = 0.001;   // m per step: the most the speed changes in one step
constexpr double kCurvatureWindow = 0.01;  // m on each side for the turning angle
constexpr double kCrossTrackGain = 1.0;   // command shift (m) per m of c's sideways error
constexpr size_t kBackSearch = 60;         // path points (0.12 m) behind the command searched for c

double uniform(std::mt19937_64& rng, double lo, double hi) {
  return lo + (hi - lo) * unit_uniform(rng);
}
// Triangular on [0, 1], peaked in the middle: passages near a gap's centre are more common.
double triangular(std::mt19937_64& rng) { return 0.5 * (unit_uniform(rng) + unit_uniform(rng)); }

double row_cylinder_radius(int row) {
  for (const Cylinder& c : kCylinders) {
    if (c.y == kRows[row].y) return c.radius;
  }
  HCP_CHECK(false, "no cylinder in row " << row);
  return 0.0;
}

struct Interval {
  double lo, hi;
};

// Where the rod's centre may cross row `row` in gap `gap` with `margin` clearance (m).
Interval gap_interval(int row, int gap, const ExpertSettings& e) {
  const Row& r = kRows[row];
  const double keep = row_cylinder_radius(row) + kRodRadius + e.margin;
  const double lo = gap == 0 ? r.splits[0] - keep - e.spread : r.splits[gap - 1] + keep;
  const double hi =
      gap == r.num_splits ? r.splits[r.num_splits - 1] + keep + e.spread : r.splits[gap] - keep;
  HCP_CHECK(lo <= hi, "empty gap " << gap << " in row " << row);
  return {lo, hi};
}

task::Point2 lerp(task::Point2 a, task::Point2 b, double t) {
  return {a.x + (b.x - a.x) * t, a.y + (b.y - a.y) * t};
}

// Chaikin corner cutting of an open polyline, end points kept.
task::Path2 chaikin(task::Path2 poly, int iterations) {
  for (int it = 0; it < iterations; ++it) {
    task::Path2 next{poly.front()};
    for (size_t i = 0; i + 1 < poly.size(); ++i) {
      next.push_back(lerp(poly[i], poly[i + 1], 0.25));
      next.push_back(lerp(poly[i], poly[i + 1], 0.75));
    }
    next.push_back(poly.back());
    poly = std::move(next);
  }
  return poly;
}

// Points every `spacing` m along `poly` (and its last point), with their arclength.
void resample(const task::Path2& poly, double spacing, task::Path2& out, std::vector<double>& arc) {
  out.assign(1, poly.front());
  arc.assign(1, 0.0);
  double total = 0.0, next = spacing;
  for (size_t i = 0; i + 1 < poly.size(); ++i) {
    const double len = std::hypot(poly[i + 1].x - poly[i].x, poly[i + 1].y - poly[i].y);
    while (len > 0 && next <= total + len) {
      out.push_back(lerp(poly[i], poly[i + 1], (next - total) / len));
      arc.push_back(next);
      next += spacing;
    }
    total += len;
  }
  if (total > arc.back()) {
    out.push_back(poly.back());
    arc.push_back(total);
  }
}

// Turning rate (1/m) at each point: the angle between the directions over kCurvatureWindow
// before and after it, per metre.
std::vector<double> curvature(const task::Path2& path) {
  const int w = std::max(1, static_cast<int>(std::lround(kCurvatureWindow / kSpacing)));
  const int n = static_cast<int>(path.size());
  std::vector<double> k(path.size(), 0.0);
  for (int i = w; i + w < n; ++i) {
    const double a1 = std::atan2(path[i].y - path[i - w].y, path[i].x - path[i - w].x);
    const double a2 = std::atan2(path[i + w].y - path[i].y, path[i + w].x - path[i].x);
    double d = std::fabs(a2 - a1);
    if (d > M_PI) d = 2 * M_PI - d;
    k[i] = d / (2 * w * kSpacing);
  }
  return k;
}

double path_clearance(const task::Path2& path) {
  double best = 1e9;
  for (const auto& p : path) best = std::min(best, clearance(p));
  return best;
}

// start -> a straight run through each row's gap at x = xs[r] (y_row +- runs[r]) -> finish.
task::Path2 waypoints(task::Point2 start, const double xs[3], const double runs[3],
                     task::Point2 finish) {
  task::Path2 poly{start};
  for (int r = 0; r < 3; ++r) {
    poly.push_back({xs[r], kRows[r].y - runs[r]});
    poly.push_back({xs[r], kRows[r].y + runs[r]});
  }
  poly.push_back(finish);
  return poly;
}

}  // namespace

ExpertPlan plan_episode(const AvoidingSettings& settings, std::uint64_t seed, int mode,
                        task::Point2 start) {
  const ExpertSettings& e = settings.expert;
  const RowChoices rows = rows_of(mode);
  std::mt19937_64 rng = make_rng(seed, "avoiding/expert/plan");

  ExpertPlan plan;
  plan.mode = mode;
  plan.pause_steps = static_cast<int>(unit_uniform(rng) * (e.max_pause + 1));
  plan.speed = uniform(rng, e.speed_min, e.speed_max);
  plan.wobble = uniform(rng, 0.0, e.speed_wobble);
  plan.wobble_period = uniform(rng, 25.0, 60.0);
  plan.wobble_phase = uniform(rng, 0.0, 2 * M_PI);

  auto accept = [&](const task::Path2& poly) {
    resample(chaikin(poly, kChaikinIterations), kSpacing, plan.path, plan.arc);
    plan.curvature = curvature(plan.path);
    plan.min_clearance = path_clearance(plan.path);
    return plan.min_clearance >= e.margin && row_choices(plan.path) == rows;
  };
  for (plan.attempts = 1; plan.attempts <= kMaxAttempts; ++plan.attempts) {
    double xs[3], runs[3];
    for (int r = 0; r < 3; ++r) {
      const Interval gap = gap_interval(r, rows[r], e);
      xs[r] = gap.lo + (gap.hi - gap.lo) * triangular(rng);
      runs[r] = uniform(rng, 0.025, 0.06);  // m, half the straight run through the gap
    }
    const task::Point2 finish{xs[2] + uniform(rng, -0.04, 0.04), uniform(rng, 0.40, 0.46)};
    if (accept(waypoints(start, xs, runs, finish))) {
      plan.arc.shrink_to_fit();
      return plan;
    }
  }
  // No draw passed: the gaps' centres with long straight runs (tested to pass from the start).
  double xs[3], runs[3];
  for (int r = 0; r < 3; ++r) {
    const Interval gap = gap_interval(r, rows[r], e);
    xs[r] = 0.5 * (gap.lo + gap.hi);
    runs[r] = 0.05;
  }
  accept(waypoints(start, xs, runs, {xs[2], 0.43}));
  return plan;
}

AvoidingExpert::AvoidingExpert(const AvoidingSettings& settings) : settings_(settings) {
  const ExpertSettings& e = settings_.expert;
  if (e.speed_min > e.speed_max) {
    throw ConfigError("env.avoiding.expert: speed_min " + std::to_string(e.speed_min) +
                      " is above speed_max " + std::to_string(e.speed_max));
  }
}

void AvoidingExpert::reset(std::uint64_t seed, std::optional<int> mode) {
  seed_ = seed;
  if (mode) {
    rows_of(*mode);  // validates
    mode_ = *mode;
  } else {
    std::mt19937_64 rng = make_rng(seed, "avoiding/expert/mode");
    mode_ = std::min(kNumModes - 1, static_cast<int>(unit_uniform(rng) * kNumModes));
  }
  planned_ = false;
  steps_ = 0;
  s_ = 0;
  speed_ = 0;
  cursor_ = 0;
}

std::vector<float> AvoidingExpert::act(const task::Observation& obs) {
  const auto it = obs.find("state");
  if (it == obs.end() || it->second.data.size() != 4) {
    throw Error("avoiding expert: the observation has no 4-value 'state'");
  }
  const std::vector<float>& state = it->second.data;
  const task::Point2 des{state[0], state[1]};
  const task::Point2 c{state[2], state[3]};
  if (!planned_) {
    plan_ = plan_episode(settings_, seed_, mode_, des);
    planned_ = true;
  }
  const int k = steps_++;
  if (k < plan_.pause_steps) return {0.0f, 0.0f};

  const int moving = k - plan_.pause_steps;
  double v = plan_.speed * (1.0 + plan_.wobble * std::sin(2 * M_PI * moving / plan_.wobble_period +
                                                          plan_.wobble_phase));
  while (cursor_ + 1 < plan_.arc.size() && plan_.arc[cursor_ + 1] <= s_) ++cursor_;
  if (std::hypot(des.x - c.x, des.y - c.y) > settings_.expert.max_lag) v *= kLagSlowdown;

  task::Point2 target;
  double s_target = s_;
  const double length = plan_.arc.back();
  if (s_ >= length) {
    target = {des.x, des.y + v};  // past the plan: straight on over the finish line
  } else {
    // Slower ahead of tight turns: the controller's overshoot grows with the speed in a turn.
    double turn = 0.0;
    for (size_t i = cursor_; i < plan_.arc.size() && plan_.arc[i] <= s_ + kTurnLookahead; ++i) {
      turn = std::max(turn, plan_.curvature[i]);
    }
    v /= 1.0 + kTurnSlowdown * turn;
    // An operator changes speed gradually: at most kSpeedStep per step (this also smooths the
    // on/off lag slowdown).
    v = std::clamp(v, speed_ - kSpeedStep, speed_ + kSpeedStep);
    speed_ = v;
    s_target = std::min(length, s_ + v);
    const auto j = std::lower_bound(plan_.arc.begin() + static_cast<std::ptrdiff_t>(cursor_),
                                    plan_.arc.end(), s_target);
    const size_t hi = std::min(static_cast<size_t>(j - plan_.arc.begin()), plan_.arc.size() - 1);
    const size_t lo = hi == 0 ? 0 : hi - 1;
    const double span = plan_.arc[hi] - plan_.arc[lo];
    target = span > 0 ? lerp(plan_.path[lo], plan_.path[hi], (s_target - plan_.arc[lo]) / span)
                      : plan_.path[hi];
  }
  // An operator steers against the rod's sideways drift: shift the command by -gain times c's
  // cross-track error from the path (the controller is underdamped; this damps its swing).
  if (!plan_.path.empty()) {
    const size_t from = cursor_ > kBackSearch ? cursor_ - kBackSearch : 0;
    size_t j = from;
    double best = 1e9;
    for (size_t i = from; i <= cursor_ && i < plan_.path.size(); ++i) {
      const double d = std::hypot(c.x - plan_.path[i].x, c.y - plan_.path[i].y);
      if (d < best) {
        best = d;
        j = i;
      }
    }
    const size_t a = j > 0 ? j - 1 : j, b = std::min(j + 1, plan_.path.size() - 1);
    double tx = plan_.path[b].x - plan_.path[a].x, ty = plan_.path[b].y - plan_.path[a].y;
    const double tn = std::hypot(tx, ty);
    if (tn > 0) {
      tx /= tn;
      ty /= tn;
      const double ex = c.x - plan_.path[j].x, ey = c.y - plan_.path[j].y;
      const double along = ex * tx + ey * ty;
      target.x -= kCrossTrackGain * (ex - along * tx);
      target.y -= kCrossTrackGain * (ey - along * ty);
    }
  }
  double dx = target.x - des.x, dy = target.y - des.y;
  const double largest = std::max(std::fabs(dx), std::fabs(dy));
  const double scale = largest > settings_.max_delta ? settings_.max_delta / largest : 1.0;
  dx *= scale;
  dy *= scale;
  s_ += (s_target - s_) * scale;
  return {static_cast<float>(dx), static_cast<float>(dy)};
}

}  // namespace hcp::envs::avoiding
