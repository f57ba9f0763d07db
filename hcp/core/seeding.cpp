#include "hcp/core/seeding.h"

#include <torch/torch.h>

#include "hcp/core/digest.h"

namespace hcp {
namespace {

std::uint64_t splitmix64(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ULL;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ULL;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBULL;
  return x ^ (x >> 31);
}

}  // namespace

std::uint64_t derive_seed(std::uint64_t root, std::string_view component) {
  return splitmix64(splitmix64(root) ^ Digest().add(component).value());
}

std::mt19937_64 make_rng(std::uint64_t root, std::string_view component) {
  return std::mt19937_64(derive_seed(root, component));
}

void seed_torch(std::uint64_t root) {
  // torch::manual_seed seeds the CPU generator and, when CUDA is initialised, every CUDA device.
  torch::manual_seed(root);
}

}  // namespace hcp
