// The top level of an experiment file. Each subsystem adds its section here as it lands
// (dataset, policy, train, sampler, eval, ...), with one line in visit_fields.
#pragma once

#include <string>
#include <vector>

#include "envs/env_settings.h"
#include "hcp/bench/bench_settings.h"
#include "hcp/core/config.h"
#include "hcp/core/run_dir.h"
#include "hcp/core/runtime_settings.h"
#include "hcp/core/settings_io.h"
#include "hcp/data/dataset_settings.h"
#include "hcp/eval/rollout_settings.h"
#include "hcp/experiment/pipeline_settings.h"
#include "hcp/policy/policy_settings.h"
#include "hcp/switching/switch_settings.h"
#include "hcp/train/distill_settings.h"
#include "hcp/train/train_settings.h"

namespace hcp::experiment {

struct ExperimentSettings {
  std::string name;         ///< required; names the run folder
  std::string description;  ///< free text, copied into reports
  RuntimeSettings runtime;  ///< device, threads, seed
  RunDirSettings run;       ///< where run folders go
  data::DatasetSettings dataset;            ///< demonstrations to train on
  policy::DiffusionPolicySettings policy;   ///< horizon, shapes, UNet, encoder, noise schedule
  policy::SamplerSettings sampler;          ///< how actions are sampled
  train::TrainSettings train;               ///< optimizer, EMA, logging, checkpoints
  envs::EnvSettings env;                    ///< the simulated task (envs/env_registry.h)
  train::DistillSettings distill;           ///< CTM + DSM distillation of the student
  bench::BenchSettings bench;               ///< what `hcp bench` times
  eval::RolloutSettings eval;               ///< how `hcp eval` rolls a policy out
  CollectSettings collect;                  ///< `hcp run`'s expert demos when dataset.path is empty
  switching::SwitchTimeSettings switch_time;  ///< `switch:` how t_s* is selected (hcp/switching)
  std::vector<TaskSpec> tasks;              ///< `hcp run`: table columns (default: the experiment)
  std::vector<MethodSpec> methods;          ///< `hcp run`: table rows (pipeline_settings.h)
  SweepSpec sweep;                          ///< `hcp run`: one key, several values
};

template <class V>
void visit_fields(V& v, ExperimentSettings& s) {
  v.field("name", s.name, Rule().required());
  v.field("description", s.description);
  v.section("runtime", s.runtime);
  v.section("run", s.run);
  v.section("dataset", s.dataset);
  v.section("policy", s.policy);
  v.section("sampler", s.sampler);
  v.section("train", s.train);
  v.section("env", s.env);
  v.section("distill", s.distill);
  v.section("bench", s.bench);
  v.section("eval", s.eval);
  v.section("collect", s.collect);
  v.section("switch", s.switch_time);
  v.field("tasks", s.tasks);
  v.field("methods", s.methods);
  v.field("sweep", s.sweep);
}

/// A loaded experiment: the composed tree (for error origins) and its typed settings.
struct Experiment {
  Config config;
  ExperimentSettings settings;
  std::vector<std::string> overrides;  ///< as given on the command line
  /// The fully resolved config as YAML: every setting in effect, defaults included.
  std::string resolved_yaml() const;
};

/// The experiment file `hcp run` uses when none is given: experiments/quickstart.yaml in the
/// current folder when it exists, else the copy embedded in the binary.
std::string default_experiment_file();

/// Loads, composes, overrides and validates. Throws ConfigError with file:line: key on bad input.
Experiment load_experiment(const std::string& file, const std::vector<std::string>& overrides);

/// `overrides` with a list given for the key the experiment sweeps (sweep.key) turned into the
/// sweep's values: `hcp run experiments/ablation_prefix.yaml sampler.prefix_steps=[0,5,10]` runs
/// those three points (docs/experiments.md, "Tasks, methods, sweeps") instead of setting the key to
/// a list.
std::vector<std::string> sweep_overrides(const std::string& file,
                                         const std::vector<std::string>& overrides);

/// Same, from YAML text (e.g. the config stored in a checkpoint); `source` names it in errors.
Experiment load_experiment_text(const std::string& text, const std::string& source,
                                const std::vector<std::string>& overrides);

}  // namespace hcp::experiment
