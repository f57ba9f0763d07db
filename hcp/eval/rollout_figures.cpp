#include "hcp/eval/rollout_figures.h"

#include <string>

#include "hcp/task/image_io.h"

namespace hcp::eval {

task::Image rollout_figure(const task::Env& env, const RolloutResult& result, int size_px) {
  std::vector<task::Path2> paths;
  std::vector<int> groups;
  // Failures first, so that the coloured successes are drawn on top of them.
  for (const bool success : {false, true}) {
    for (const EpisodeRecord& e : result.episodes) {
      if (e.success != success) continue;
      paths.push_back(e.trace);
      groups.push_back(success ? e.mode.mode : -1);
    }
  }
  return env.render_paths(paths, groups, size_px);
}

bool write_rollout_figure(const std::filesystem::path& path, const task::Env& env,
                          const RolloutResult& result, int size_px) {
  const task::Image figure = rollout_figure(env, result, size_px);
  if (figure.empty()) return false;  // an env without a renderer
  task::write_png(path, figure);
  return true;
}

std::vector<std::filesystem::path> write_rollout_videos(const std::filesystem::path& folder,
                                                        const RolloutResult& result, double fps) {
  std::vector<std::filesystem::path> written;
  for (const EpisodeRecord& e : result.episodes) {
    if (e.frames.empty()) continue;
    std::filesystem::create_directories(folder);
    const auto path = folder / ("episode_" + std::to_string(e.index) + ".mp4");
    task::Mp4Writer video(path, fps);
    for (const task::Image& frame : e.frames) video.write(frame);
    video.close();
    written.push_back(path);
  }
  return written;
}

}  // namespace hcp::eval
