#include "hcp/models/obs_key_spec.h"

namespace hcp::models {

const char* to_string(ObsKeyType type) { return enum_name(type); }

}  // namespace hcp::models
