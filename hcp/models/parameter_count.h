// Parameter counts of a module, per child, for `hcp info model` (docs/teacher.md lists the counts
// our models must reproduce: 65,783,298 / 251,511,938 / 11,197,088). Torch-free header.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace torch::nn {
class Module;
}  // namespace torch::nn

namespace hcp::models {

/// One row of a parameter table: a submodule's dotted path and its number of scalar parameters.
struct ParameterCount {
  std::string component;
  int64_t parameters = 0;
};

/// Total number of scalar parameters (frozen ones included; buffers excluded).
int64_t count_parameters(const torch::nn::Module& module);

/// One row per submodule `depth` levels below `module` (dotted paths such as
/// "down_modules.0"; a branch that ends earlier gets one row at its leaf), a "<path>(own)" row for
/// parameters registered directly on a module above that depth, and a final "total" row. The rows
/// before the total sum to it. Submodules without parameters are left out. depth >= 1.
std::vector<ParameterCount> count_parameters_by_child(const torch::nn::Module& module,
                                                      int depth = 1);

}  // namespace hcp::models
