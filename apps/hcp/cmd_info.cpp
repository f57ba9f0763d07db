// hcp info dataset FILE.h5: what a dataset holds. (Later: info model, info schedule.)
#include <iostream>

#include "command.h"
#include "hcp/data/dataset_file.h"
#include "hcp/data/dataset_summary.h"

namespace hcp::cli {

void add_info_command(CLI::App& root, Commands& commands) {
  CLI::App* info = root.add_subcommand("info", "Describe datasets (and, later, models, schedules)");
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
}

}  // namespace hcp::cli
