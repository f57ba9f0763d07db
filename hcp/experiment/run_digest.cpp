#include "hcp/experiment/run_digest.h"

#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "hcp/core/atomic_file.h"
#include "hcp/core/digest.h"
#include "hcp/core/error.h"
#include "hcp/core/numerics.h"
#include "hcp/core/system_info.h"
#include "hcp/core/text.h"
#include "hcp/policy/checkpoint.h"

namespace fs = std::filesystem;

namespace hcp::experiment {

std::string results_quality_text(const std::string& csv_text) {
  std::istringstream lines(csv_text);
  std::string line, header, out;
  std::getline(lines, header);
  std::vector<std::string> names;
  std::istringstream h(header);
  for (std::string cell; std::getline(h, cell, ',');) names.push_back(cell);
  while (std::getline(lines, line)) {
    std::istringstream l(line);
    std::string cell;
    for (std::size_t i = 0; std::getline(l, cell, ','); ++i) {
      const std::string& n = i < names.size() ? names[i] : "";
      if (n.find("ms") == std::string::npos && n.find("episode_s") == std::string::npos) {
        out += cell + ",";
      }
    }
    out += "\n";
  }
  return out;
}

namespace {

std::string read_whole(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path.string() + ": cannot read");
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

}  // namespace

RunDigest digest_run(const std::vector<std::pair<std::string, fs::path>>& checkpoints,
                     const std::vector<std::pair<std::string, fs::path>>& evaluations,
                     const fs::path& results_csv) {
  RunDigest d;
  Digest all;
  for (const auto& [name, path] : checkpoints) {
    d.weights.emplace_back(name, policy::Checkpoint::open(path).weights_digest());
    all.add(name + "=" + d.weights.back().second + "\n");
  }
  for (const auto& [name, path] : evaluations) {
    nlohmann::json episodes = nlohmann::json::parse(read_whole(path)).at("episodes");
    for (auto& e : episodes) e.erase("wall_s");  // the only field that differs run to run
    d.episodes.emplace_back(name, digest_text(episodes.dump()));
    all.add(name + "=" + d.episodes.back().second + "\n");
  }
  d.results = digest_text(results_quality_text(read_whole(results_csv)));
  all.add("results=" + d.results + "\n");
  d.pipeline = all.hex();
  return d;
}

void write_run_digest(const fs::path& file, const RunDigest& digest) {
  const NumericsState numerics = numerics_state();
  nlohmann::ordered_json j;
  j["pipeline"] = digest.pipeline;
  j["results"] = digest.results;
  nlohmann::ordered_json weights = nlohmann::ordered_json::array();
  for (const auto& [name, value] : digest.weights)
    weights.push_back({{"stage", name}, {"digest", value}});
  j["weights"] = weights;
  nlohmann::ordered_json episodes = nlohmann::ordered_json::array();
  for (const auto& [name, value] : digest.episodes) {
    episodes.push_back({{"stage", name}, {"digest", value}});
  }
  j["episodes"] = episodes;
  j["numerics"] = numerics_name(numerics.mode);
  j["numerics_detail"] = numerics.describe();
  j["cpu"] = system_info().cpu;
  j["cpu_flags"] = numerics.cpu_flags;
  write_file_atomic(file, j.dump(2) + "\n");
}

}  // namespace hcp::experiment
