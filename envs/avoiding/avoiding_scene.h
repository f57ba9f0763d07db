// The Avoiding scene as MuJoCo model: the MJCF text generated from the geometry and the
// settings, and its compilation.
//
// The model is loaded from memory through a MuJoCo virtual file system (mjVFS): nothing is
// written to disk, so envs built in parallel threads never race on a file. Bodies and geoms:
//   world: the six cylinders (D3IL's names, avoiding_geometry.h), static
//   "rod" body on slide joints "x" and "y" (qpos = world x, y in m), geom "rod": a cylinder of
//   radius 0.01 m spanning z 0..0.1 m, so that it overlaps every obstacle in height
//   actuators "ax", "ay": position servos (kp) on x and y; joint damping gives kd
// No gravity (the rod moves in the plane at fixed height), Euler integration, 1 ms steps.
#pragma once

#include <mujoco/mujoco.h>

#include <memory>
#include <string>

#include "envs/avoiding/avoiding_settings.h"

namespace hcp::envs::avoiding {

/// RAII owners of MuJoCo's C handles.
struct MjModelDeleter {
  void operator()(mjModel* m) const { mj_deleteModel(m); }
};
struct MjDataDeleter {
  void operator()(mjData* d) const { mj_deleteData(d); }
};
using MjModelPtr = std::unique_ptr<mjModel, MjModelDeleter>;
using MjDataPtr = std::unique_ptr<mjData, MjDataDeleter>;

/// The MJCF document of the scene.
std::string avoiding_mjcf(const AvoidingSettings& settings);

/// Compiles avoiding_mjcf(settings); throws hcp::Error with MuJoCo's message when it fails.
MjModelPtr load_avoiding_model(const AvoidingSettings& settings);

/// A fresh mjData for `model`; throws hcp::Error when MuJoCo cannot allocate it.
MjDataPtr make_data(const mjModel& model);

}  // namespace hcp::envs::avoiding
