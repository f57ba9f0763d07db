// hcp info dataset FILE.h5 | info model FILE.yaml | info schedule FILE.yaml
#include <iostream>
#include <memory>

#include "command.h"
#include "hcp/data/dataset_file.h"
#include "hcp/data/dataset_summary.h"
#include "hcp/diffusion/ddpm_scheduler.h"
#include "hcp/diffusion/schedule_csv.h"
#include "hcp/experiment/training_inputs.h"
#include "hcp/models/parameter_count.h"
#include "hcp/models/parameter_table.h"
#include "hcp/policy/diffusion_model.h"
#include "hcp/policy/obs_preprocess.h"

namespace hcp::cli {

void add_info_command(CLI::App& root, Commands& commands) {
  CLI::App* info = root.add_subcommand("info", "Describe datasets, models and noise schedules");
  info->require_subcommand(1);

  auto file = std::make_shared<std::string>();
  CLI::App* dataset = info->add_subcommand(
      "dataset", "Episodes, steps, per-key shape/dtype/min/max, episode lengths of an HDF5 dataset");
  dataset->add_option("FILE", *file, "HDF5 dataset (robomimic layout)")->required();
  commands.push_back({dataset, [file] {
                        const data::DatasetFile dataset_file = data::DatasetFile::open(*file);
                        std::cout << data::format_dataset_summary(
                            data::summarize_dataset(dataset_file));
                        return 0;
                      }});

  const ExperimentCommand model = add_experiment_command(
      *info, "model",
      "Parameter count per component of an experiment's policy (shapes from policy.shape_meta, "
      "else from dataset.path)");
  commands.push_back(
      {model.app, [args = model.args] {
         const experiment::Experiment e = load_experiment_args(args->experiment);
         const policy::PolicyShape shape = experiment::experiment_policy_shape(e.settings);
         const policy::DiffusionModel net(shape, e.settings.policy);
         std::cout << "model of '" << e.settings.name << "': " << policy::policy_shape_json(shape)
                   << "\n"
                   << models::format_parameter_table(models::count_parameters_by_child(*net, 1))
                   << "\nin detail:\n"
                   << models::format_parameter_table(models::count_parameters_by_child(*net, 2));
         return 0;
       }});

  const ExperimentCommand schedule = add_experiment_command(
      *info, "schedule",
      "The teacher's noise schedule as CSV: t, beta, alphas_cumprod, alpha, sigma");
  commands.push_back({schedule.app, [args = schedule.args] {
                        const experiment::Experiment e = load_experiment_args(args->experiment);
                        std::cout << diffusion::schedule_csv(
                            diffusion::DdpmScheduler(e.settings.policy.noise_scheduler));
                        return 0;
                      }});
}

}  // namespace hcp::cli
