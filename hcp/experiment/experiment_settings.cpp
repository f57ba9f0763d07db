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

std::vector<std::string> sweep_overrides(const std::string& file,
                                         const std::vector<std::string>& overrides) {
  std::vector<std::string> out = overrides;
  for (size_t i = 0; i < out.size(); ++i) {
    const size_t eq = out[i].find('=');
    if (eq == std::string::npos || out[i].rfind("sweep.", 0) == 0 || out[i][eq + 1] != '[')
      continue;
    std::vector<std::string> others = out;
    others.erase(others.begin() + static_cast<std::ptrdiff_t>(i));
    if (load_experiment(file, others).settings.sweep.key == out[i].substr(0, eq)) {
      out[i] = "sweep." + out[i];
    }
  }
  return out;
}

}  // namespace hcp::experiment
