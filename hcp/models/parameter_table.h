// Text rendering of parameter counts (`hcp info model`). Torch-free.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "hcp/models/parameter_count.h"

namespace hcp::models {

/// 65783298 -> "65,783,298"; negative numbers keep their sign ("-1,000").
std::string with_thousands_separators(int64_t value);

/// An aligned two-column table, one line per row, with a header line:
///   component               parameters
///   diffusion_step_encoder     1,051,904
///   ...
///   total                     65,783,298
/// Names are left-aligned, counts right-aligned with thousands separators.
std::string format_parameter_table(const std::vector<ParameterCount>& rows);

}  // namespace hcp::models
