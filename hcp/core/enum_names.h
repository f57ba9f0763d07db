// The names of an enum class's values, listed once next to the enum: what settings files, help
// texts and messages call them (the enum Codec of hcp/core/settings_io.h reads and writes them).
//
//   enum class OdeSolver { ddim, heun };
//   HCP_ENUM_NAMES(OdeSolver, {OdeSolver::ddim, "ddim"}, {OdeSolver::heun, "heun"});
//
// in the enum's own namespace: enum_name() and the Codec find the list there by argument-dependent
// lookup of enum_names_of(E).
#pragma once

#include <utility>

namespace hcp {

/// The name of an enum value ("?" for a value without one).
template <class E>
const char* enum_name(E value) {
  for (const auto& [v, name] : enum_names_of(E{})) {
    if (v == value) return name;
  }
  return "?";
}

}  // namespace hcp

/// Lists the names of enum E's values (pairs {E::value, "name"}), in E's namespace.
#define HCP_ENUM_NAMES(E, ...)                                          \
  inline const auto& enum_names_of(E) {                                 \
    static constexpr std::pair<E, const char*> names[] = {__VA_ARGS__}; \
    return names;                                                       \
  }                                                                     \
  static_assert(true)
