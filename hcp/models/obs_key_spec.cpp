#include "hcp/models/obs_key_spec.h"

namespace hcp::models {

const char* to_string(ObsKeyType type) {
  switch (type) {
    case ObsKeyType::LowDim:
      return "low_dim";
    case ObsKeyType::Rgb:
      return "rgb";
  }
  return "low_dim";
}

std::optional<ObsKeyType> parse_obs_key_type(const std::string& text) {
  if (text == "low_dim") return ObsKeyType::LowDim;
  if (text == "rgb") return ObsKeyType::Rgb;
  return std::nullopt;
}

}  // namespace hcp::models
