// Top-down pictures of the Avoiding scene (OpenCV inside, plain RGB images outside).
//
// The picture shows the world window x 0.10..0.90 m (left to right) and y -0.34..0.46 m (bottom
// to top): start at the bottom, finish line (green) at the top, the six cylinders in red.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <vector>

#include "hcp/task/env.h"

namespace hcp::envs::avoiding {

/// What render_scene() draws over the scene.
struct SceneDrawing {
  task::Path2 trace;                     ///< measured positions so far (blue line)
  std::optional<task::Point2> commanded; ///< des (orange cross)
  std::optional<task::Point2> measured;  ///< c: the rod, drawn to scale
};

/// The scene with `drawing` on it, size_px x size_px.
task::Image render_scene(const SceneDrawing& drawing, int size_px);

/// The empty scene with path i drawn in the colour of groups[i] (mode_colour); groups may be
/// empty (all grey) or have one entry per path. Throws hcp::Error on a size mismatch.
task::Image render_avoiding_paths(const std::vector<task::Path2>& paths,
                                 const std::vector<int>& groups, int size_px);

/// A 24-colour palette for the modes (RGB); any group outside 0..23 is grey.
std::array<std::uint8_t, 3> mode_colour(int group);

}  // namespace hcp::envs::avoiding
