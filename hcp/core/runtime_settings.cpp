#include "hcp/core/runtime_settings.h"

#include <cstdlib>

namespace hcp {

std::optional<DeviceSpec> DeviceSpec::parse(const std::string& text) {
  DeviceSpec spec;
  if (text == "auto") return spec;
  if (text == "cpu") {
    spec.kind = Kind::Cpu;
    return spec;
  }
  if (text == "cuda") {
    spec.kind = Kind::Cuda;
    return spec;
  }
  if (text.rfind("cuda:", 0) == 0 && text.size() > 5 && text.size() <= 8) {
    const std::string digits = text.substr(5);
    if (digits.find_first_not_of("0123456789") != std::string::npos) return std::nullopt;
    spec.kind = Kind::Cuda;
    spec.index = std::atoi(digits.c_str());
    return spec;
  }
  return std::nullopt;
}

std::string DeviceSpec::str() const {
  switch (kind) {
    case Kind::Auto: return "auto";
    case Kind::Cpu: return "cpu";
    case Kind::Cuda: return index < 0 ? "cuda" : "cuda:" + std::to_string(index);
  }
  return "auto";
}

}  // namespace hcp
