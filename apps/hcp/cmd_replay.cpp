// hcp replay FILE.h5 [key=value ...] [--figure PNG]: drives the dataset's env open-loop with each
// episode's actions, from the state of the episode's first observation, and reports success,
// collisions and modes per episode and in total. The env settings are those stored by
// `hcp collect` (env_args.settings), else the defaults; overrides as for collect. The work is
// hcp/experiment/replay_demos.h.
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "command.h"
#include "hcp/core/error.h"
#include "hcp/experiment/replay_demos.h"
#ifdef HCP_WITH_OPENCV
#include "hcp/task/image_io.h"
#endif

namespace hcp::cli {
namespace {

// "success", "collision at step 57", "step limit" or "actions ran out".
std::string outcome_text(const experiment::ReplayedEpisode& episode) {
  switch (episode.outcome) {
    case experiment::ReplayOutcome::kSuccess:
      return "success";
    case experiment::ReplayOutcome::kCollision:
      return "collision at step " + std::to_string(episode.replayed);
    case experiment::ReplayOutcome::kStepLimit:
      return "step limit";
    case experiment::ReplayOutcome::kActionsRanOut:
      return "actions ran out";
  }
  return "";
}

}  // namespace

void add_replay_command(CLI::App& root, Commands& commands) {
  struct Args {
    std::string file;
    std::vector<std::string> overrides;
    std::string figure;
  };
  auto args = std::make_shared<Args>();
  CLI::App* app = root.add_subcommand(
      "replay", "Replay a dataset's actions open-loop in its env: success, collisions, modes");
  app->add_option("FILE", args->file, "HDF5 dataset (hcp collect, hcp import)")->required();
  app->add_option("overrides", args->overrides, "env settings as key.path=value");
  app->add_option("--figure", args->figure, "draw the replayed paths, coloured by mode (PNG)");

  commands.push_back(
      {app, [args] {
         experiment::ReplayRequest request;
         request.dataset = args->file;
         request.overrides = args->overrides;
#ifdef HCP_WITH_OPENCV
         request.draw_figure = !args->figure.empty();
#endif
         request.on_start = [args](const experiment::ReplayStart& start) {
           std::printf("replaying %zu episodes of %s in env '%s' (%s settings)\n", start.episodes,
                       args->file.c_str(), start.env_type.c_str(),
                       start.stored_settings ? "stored" : "default");
         };
         request.on_episode = [](const experiment::ReplayedEpisode& episode) {
           std::printf(
               "  %-8s %-16s %4lld rows, %4lld replayed: %-22s mode %2d %-18s (recorded %2d)\n",
               episode.name.c_str(), episode.source_file.c_str(),
               static_cast<long long>(episode.rows), static_cast<long long>(episode.replayed),
               outcome_text(episode).c_str(), episode.label.mode, episode.label.name.c_str(),
               episode.recorded_mode);
         };
         const experiment::ReplayResult result = experiment::replay_demonstrations(request);

         const int total = result.episodes;
         std::printf(
             "success %d of %d (%.1f%%), collisions %d, step limit %d, actions ran out %d; "
             "mode as recorded: %d of %d\n",
             result.successes, total, 100.0 * result.successes / total, result.collisions,
             result.step_limits, result.actions_ran_out, result.same_mode, total);
         if (result.lag_steps > 0) {
           std::printf("lag |des - c|: mean %.4f m, p95 %.4f m\n", result.lag_mean, result.lag_p95);
         }
         for (const experiment::ReplayStateError& err : result.state_errors) {
           std::printf("after %2d actions: %-18s median %.4g, p90 %.4g (%d episodes)\n", err.steps,
                       err.name.c_str(), err.median, err.p90, err.episodes);
         }
         for (const experiment::RecordedStateInfo& info : result.recorded_info) {
           std::printf(
               "recorded %-9s final median %.4f, mean of episode maxima %.4f, maxima >= 1: "
               "%d of %d\n",
               info.name.c_str(), info.final_median, info.max_mean, info.max_at_least_one, total);
         }
         const eval::ModeDiversity& d = result.diversity;
         std::printf("modes of the successes: %d distinct, entropy %.3f bits, D3IL entropy %.3f\n",
                     d.distinct_modes, d.entropy_bits, d.entropy_d3il);
#ifdef HCP_WITH_OPENCV
         if (!args->figure.empty() && result.figure.empty()) {
           std::printf("figure: not drawn (the env has no renderer)\n");
         } else if (!args->figure.empty()) {
           task::write_png(args->figure, result.figure);
           std::printf("figure -> %s\n", args->figure.c_str());
         }
#else
    if (!args->figure.empty()) throw UsageError("--figure needs a build with OpenCV");
#endif
         return 0;
       }});
}

}  // namespace hcp::cli
