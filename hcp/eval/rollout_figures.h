// Figures and videos of an evaluation: every rollout's trace over the empty scene, coloured by
// its mode (failures grey), and an mp4 of each episode whose frames were kept.
#pragma once

#include <filesystem>
#include <vector>

#include "hcp/task/env.h"
#include "hcp/eval/episode_record.h"

namespace hcp::eval {

/// The traces of all episodes drawn by `env` (any env of the task), size_px wide; an empty image
/// when the env draws nothing.
task::Image rollout_figure(const task::Env& env, const RolloutResult& result, int size_px = 512);

/// Writes rollout_figure() as PNG (atomically) and returns true; returns false and writes
/// nothing when the env draws nothing.
bool write_rollout_figure(const std::filesystem::path& path, const task::Env& env,
                          const RolloutResult& result, int size_px = 512);

/// Writes <folder>/episode_<index>.mp4 for every episode that kept frames; returns the files.
/// fps: frames per second (e.g. the env's control rate).
std::vector<std::filesystem::path> write_rollout_videos(const std::filesystem::path& folder,
                                                        const RolloutResult& result, double fps);

}  // namespace hcp::eval
