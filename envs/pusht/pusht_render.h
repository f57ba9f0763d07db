// Pictures of the Push-T scene (OpenCV inside, plain RGB images outside), in DP's colours: white
// background, light-grey walls, the goal T light green, the block light slate grey, the agent
// royal blue. No action marker (DP's image observation has none). Any size: the workspace's
// 512 px are scaled to size_px; sizes under 256 px are drawn at 4x and area-averaged down, so a
// 96 x 96 observation is anti-aliased like DP's resized render.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "envs/pusht/pusht_geometry.h"
#include "hcp/task/env.h"

namespace hcp::envs::pusht {

/// What render_scene() draws.
struct SceneDrawing {
  Pose2 block;
  Point2 agent;
  Pose2 goal;
  task::Path2 trace;  ///< the agent's path so far (drawn when it has 2 or more points)
};

/// The scene, size_px x size_px.
task::Image render_scene(const SceneDrawing& drawing, int size_px);

/// The scene into `out` as [3, size, size] floats in [0, 1] (the image observation).
void render_observation(const SceneDrawing& drawing, int size_px, std::vector<float>& out);

/// The goal T alone with path i drawn in the colour of groups[i] (mode_colour); groups may be
/// empty (all grey) or have one entry per path. Throws hcp::Error on a size mismatch.
task::Image render_pusht_paths(const std::vector<task::Path2>& paths, const std::vector<int>& groups,
                              int size_px);

/// The colours of Push-T's two modes (RGB); any other group is grey.
std::array<std::uint8_t, 3> mode_colour(int group);

}  // namespace hcp::envs::pusht
