#include "hcp/experiment/stage_cache.h"

#include <cctype>
#include <fstream>

#include "hcp/core/atomic_file.h"

namespace hcp::experiment {

std::optional<StageRecord> read_stage_record(const std::filesystem::path& folder,
                                             const std::string& file) {
  std::ifstream in(folder / file);
  if (!in) return std::nullopt;
  try {
    const nlohmann::json j = nlohmann::json::parse(in);
    StageRecord r;
    r.stage = j.at("stage").get<std::string>();
    r.key = j.at("key").get<std::string>();
    r.inputs = j.at("inputs").get<std::map<std::string, std::string>>();
    r.output = j.value("output", "");
    r.output_digest = j.value("output_digest", "");
    r.seconds = j.value("seconds", 0.0);
    r.summary = j.value("summary", nlohmann::json::object());
    return r;
  } catch (const nlohmann::json::exception&) {
    return std::nullopt;  // a damaged record is treated as absent: the stage runs again
  }
}

void write_stage_record(const std::filesystem::path& folder, const StageRecord& r,
                        const std::string& file) {
  const nlohmann::json j = {{"stage", r.stage},   {"key", r.key},
                            {"inputs", r.inputs}, {"output", r.output},
                            {"output_digest", r.output_digest},
                            {"seconds", r.seconds}, {"summary", r.summary}};
  write_file_atomic(folder / file, j.dump(2) + "\n");
}

std::string slug(const std::string& name) {
  std::string out;
  for (unsigned char c : name) {
    if (std::isalnum(c)) {
      out += static_cast<char>(std::tolower(c));
    } else if (!out.empty() && out.back() != '-') {
      out += '-';
    }
  }
  while (!out.empty() && out.back() == '-') out.pop_back();
  return out.empty() ? "unnamed" : out;
}

}  // namespace hcp::experiment
