// hcp collect ENV --episodes N --seed S --out FILE.h5 [--mode M] [--figure PNG] [key=value ...]:
// scripted-expert demonstrations of an env, only the successful ones, in the dataset layout of
// hcp/data/dataset_file.h (robomimic). Overrides set env settings: "avoiding.expert.margin=0.015"
// or "env.avoiding.expert.margin=0.015". The work is hcp/experiment/collect_demos.h.
#include <cstdio>
#include <iostream>

#include "command.h"
#include "envs/env_registry.h"
#include "hcp/core/error.h"
#include "hcp/experiment/collect_demos.h"

namespace hcp::cli {
namespace {

// "avoiding.x=1" -> "env.avoiding.x=1"; "env.avoiding.x=1" stays.
std::vector<std::string> env_overrides(const std::vector<std::string>& arguments) {
  std::vector<std::string> out;
  for (const auto& a : arguments) {
    if (!is_override(a)) {
      throw UsageError("'" + a + "' is not a key.path=value override (e.g. avoiding.max_steps=300)");
    }
    out.push_back(a.rfind("env.", 0) == 0 ? a : "env." + a);
  }
  return out;
}

}  // namespace

void add_collect_command(CLI::App& root, Commands& commands) {
  struct Args {
    std::string env;
    std::vector<std::string> overrides;
    experiment::CollectSettings collect;
    std::string out;
    std::string figure;
  };
  auto args = std::make_shared<Args>();
  CLI::App* app = root.add_subcommand(
      "collect", "Collect scripted-expert demonstrations of an env (successful episodes only)");
  app->add_option("ENV", args->env, "env type: " + envs::env_types_help())->required();
  app->add_option("overrides", args->overrides,
                  "env settings as key.path=value, e.g. avoiding.expert.margin=0.015 or "
                  "pusht.obs=state");
  app->add_option("--episodes", args->collect.episodes, "demonstrations to write")
      ->capture_default_str()->check(CLI::Range(1, 1000000));
  app->add_option("--seed", args->collect.seed, "root seed: same seed, same dataset")
      ->capture_default_str();
  app->add_option("--out", args->out, "output HDF5 file (written atomically)")->required();
  app->add_option("--mode", args->collect.mode,
                  "balanced (each block of all modes once, shuffled), random (drawn per "
                  "episode), or a mode id")
      ->capture_default_str();
  app->add_option("--figure", args->figure, "also draw every demonstration, coloured by mode (PNG)");

  commands.push_back(
      {app, [args] {
         experiment::CollectRequest request;
         request.env = envs::parse_env_settings("env:\n  type: " + args->env + "\n",
                                                "<command line>", env_overrides(args->overrides));
         request.collect = args->collect;
         request.out = args->out;
         request.figure = args->figure;
         const experiment::CollectSummary summary = experiment::collect_demonstrations(request);
         std::printf("collected %d demonstrations -> %s (%.1f s)\n", summary.kept,
                     args->out.c_str(), summary.seconds);
         std::fputs(experiment::format_collect_summary(summary).c_str(), stdout);
         if (!args->figure.empty()) std::printf("figure -> %s\n", args->figure.c_str());
         return 0;
       }});
}

}  // namespace hcp::cli
