#include "hcp/experiment/experiment_settings.h"

#include <filesystem>

namespace hcp::experiment {

std::string Experiment::resolved_yaml() const { return yaml_text(settings_to_yaml(settings)); }

std::string default_experiment_file() {
  const std::string local = "experiments/quickstart.yaml";
  std::error_code ec;
  return std::filesystem::is_regular_file(local, ec) ? local : "embedded:" + local;
}

Experiment load_experiment(const std::string& file, const std::vector<std::string>& overrides) {
  Experiment experiment;
  experiment.config = load_config(file, overrides);
  experiment.settings = parse_settings<ExperimentSettings>(experiment.config);
  experiment.overrides = overrides;
  return experiment;
}

Experiment load_experiment_text(const std::string& text, const std::string& source,
                                const std::vector<std::string>& overrides) {
  Experiment experiment;
  experiment.config = load_config_text(text, source, overrides);
  experiment.settings = parse_settings<ExperimentSettings>(experiment.config);
  experiment.overrides = overrides;
  return experiment;
}

}  // namespace hcp::experiment
