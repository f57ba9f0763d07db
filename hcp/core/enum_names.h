// The names of an enum class's values, listed once next to the enum: what settings files, help
// texts and messages call them (the enum Codec of hcp/core/settings_io.h reads and writes them).
#pragma once

#include <utility>

namespace hcp {

/// Specialise with HCP_ENUM_NAMES next to the enum.
template <class E>
struct EnumNames;

/// The name of an enum value (`unknown` for a value without one).
template <class E>
const char* enum_name(E value, const char* unknown = "?") {
  for (const auto& [v, name] : EnumNames<E>::values) {
    if (v == value) return name;
  }
  return unknown;
}

}  // namespace hcp

/// The names of enum E's values, in namespace hcp:
///   HCP_ENUM_NAMES(models::WeightPrecision, {models::WeightPrecision::fp32, "fp32"},
///                  {models::WeightPrecision::bf16, "bf16"});
#define HCP_ENUM_NAMES(E, ...)                                           \
  template <>                                                            \
  struct EnumNames<E> {                                                  \
    static constexpr std::pair<E, const char*> values[] = {__VA_ARGS__}; \
  }
