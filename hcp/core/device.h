// Resolving runtime.device against the machine.
#pragma once

#include <c10/core/Device.h>

#include "hcp/core/runtime_settings.h"

namespace hcp {

/// auto -> CUDA when available, else CPU. Asking for CUDA (or a CUDA index) that this machine or
/// this LibTorch build does not have is a ConfigError that says so.
c10::Device resolve_device(const DeviceSpec& spec);

}  // namespace hcp
