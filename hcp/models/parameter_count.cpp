#include "hcp/models/parameter_count.h"

#include <torch/torch.h>

namespace hcp::models {
namespace {

int64_t sum_numel(const std::vector<torch::Tensor>& tensors) {
  int64_t n = 0;
  for (const torch::Tensor& t : tensors) {
    if (t.defined()) n += t.numel();
  }
  return n;
}

std::string join(const std::string& path, const std::string& name) {
  return path.empty() ? name : path + "." + name;
}

void collect(const torch::nn::Module& module, const std::string& path, int remaining,
             std::vector<ParameterCount>& rows) {
  const auto children = module.named_children();
  if (remaining <= 0 || children.is_empty()) {
    const int64_t n = sum_numel(module.parameters(/*recurse=*/true));
    if (n > 0) rows.push_back({path.empty() ? "(own)" : path, n});
    return;
  }
  const int64_t own = sum_numel(module.parameters(/*recurse=*/false));
  if (own > 0) rows.push_back({path + "(own)", own});
  for (const auto& child : children) {
    collect(*child.value(), join(path, child.key()), remaining - 1, rows);
  }
}

}  // namespace

int64_t count_parameters(const torch::nn::Module& module) {
  return sum_numel(module.parameters(/*recurse=*/true));
}

std::vector<ParameterCount> count_parameters_by_child(const torch::nn::Module& module, int depth) {
  std::vector<ParameterCount> rows;
  collect(module, "", std::max(depth, 1), rows);
  rows.push_back({"total", count_parameters(module)});
  return rows;
}

}  // namespace hcp::models
