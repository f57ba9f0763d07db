// Loads shared/reference/ddpm_schedules.json (computed independently of this code base): four
// schedules, squaredcos_cap_v2 and linear for K = 80 and 100, each with betas, alphas_cumprod,
// alpha and sigma over t = 0..K-1. A fresh clone has no ../shared: load() returns nullopt then.
#pragma once

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "test/support/temp_dir.h"

namespace hcp::diffusion::test {

struct ReferenceSchedule {
  std::string name;           ///< e.g. "squaredcos_cap_v2_K80"
  std::string beta_schedule;  ///< "squaredcos_cap_v2" | "linear"
  int64_t num_train_timesteps = 0;
  std::vector<double> betas, alphas_cumprod, alpha, sigma;
};

inline std::string reference_path() {
  const auto shared = hcp::test::shared_dir();
  return shared.empty() ? std::string() : (shared / "reference" / "ddpm_schedules.json").string();
}

inline constexpr const char* kReferenceSkipped =
    "../shared/reference/ddpm_schedules.json not found";

/// Every entry but "note", in file order; nullopt when the file does not exist.
inline std::optional<std::vector<ReferenceSchedule>> load_reference_schedules() {
  if (reference_path().empty() || !std::filesystem::exists(reference_path())) return std::nullopt;
  std::ifstream in(reference_path());
  const nlohmann::json json = nlohmann::json::parse(in);
  std::vector<ReferenceSchedule> out;
  for (const auto& [name, entry] : json.items()) {
    if (name == "note") continue;
    ReferenceSchedule r;
    r.name = name;
    const auto split = name.rfind("_K");
    r.beta_schedule = name.substr(0, split);
    r.num_train_timesteps = std::stoll(name.substr(split + 2));
    r.betas = entry.at("betas").get<std::vector<double>>();
    r.alphas_cumprod = entry.at("alphas_cumprod").get<std::vector<double>>();
    r.alpha = entry.at("alpha").get<std::vector<double>>();
    r.sigma = entry.at("sigma").get<std::vector<double>>();
    out.push_back(std::move(r));
  }
  return out;
}

}  // namespace hcp::diffusion::test
