// Deterministic seeding: one root seed (runtime.seed) seeds LibTorch's global generator, and every
// component (dataset split, env resets, noise of each sampler, ...) derives its own seed from the
// root and a stable name, so that adding a component never shifts the random streams of others.
#pragma once

#include <cstdint>
#include <random>
#include <string_view>

namespace hcp {

/// A 64-bit seed for `component`, a pure function of (root, component): SplitMix64 finalizer
/// over the root mixed with the FNV-1a hash of the name.
std::uint64_t derive_seed(std::uint64_t root, std::string_view component);

/// A standard engine seeded with derive_seed(root, component).
std::mt19937_64 make_rng(std::uint64_t root, std::string_view component);

/// Uniform in [0, 1) from the top 53 bits of one draw: the same values on every standard library
/// (the distributions of <random> are implementation-defined), for envs and experts.
inline double unit_uniform(std::mt19937_64& rng) {
  return static_cast<double>(rng() >> 11) * 0x1.0p-53;
}

/// Seeds LibTorch's default CPU generator (and CUDA's, when present) with `root`.
void seed_torch(std::uint64_t root);

}  // namespace hcp
