// The check `hcp export` runs after writing an archive (docs/export.md): the archive, loaded as a
// deployment loads it (scripted_policy.h), against the eager policy it was exported from, on a
// random observation batch with the same noise.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace hcp::policy {
class HybridPolicy;
}

namespace hcp::exporting {

struct ArchiveCheck {
  double max_difference = 0.0;        ///< max |eager - archive| over the batch's actions
  std::int64_t batch = 0;             ///< observations compared
  int nfe = 0;                        ///< the loaded archive's network evaluations per call
  std::int64_t parameters = 0;        ///< of the loaded archive's module
  std::vector<std::string> obs_keys;  ///< the archive's inputs, in order
};

/// Loads `archive` and runs its predict_action and `eager`'s on the same `batch` observations
/// (spread over the normalizer's range; images in [0, 1]) with the same noise. Throws Error
/// naming the archive when they differ by more than `tolerance` (an export bug).
ArchiveCheck check_archive(policy::HybridPolicy& eager, const std::filesystem::path& archive,
                           std::int64_t batch = 4, double tolerance = 1e-4);

}  // namespace hcp::exporting
