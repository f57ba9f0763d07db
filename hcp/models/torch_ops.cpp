#include "hcp/models/torch_ops.h"

#include <torch/library.h>

#include <string>

#include "hcp/models/conv1d_gemm.h"
#include "hcp/models/mish.h"

namespace hcp::models {
namespace {

ConvImpl conv_impl_named(const std::string& name) {
  if (name == "auto") return ConvImpl::automatic;
  if (name == "gemm") return ConvImpl::gemm;
  TORCH_CHECK(name == "aten", "hcp::conv1d: impl must be auto, gemm or aten, got '", name, "'");
  return ConvImpl::aten;
}

at::Tensor conv1d_op(const at::Tensor& x, const at::Tensor& weight,
                     const c10::optional<at::Tensor>& bias, std::int64_t stride,
                     std::int64_t padding, c10::string_view impl) {
  TORCH_CHECK(x.dim() == 3 && weight.dim() == 3, "hcp::conv1d: x [B, C_in, T] and weight [C_out, ",
              "C_in, k] expected, got ", x.sizes(), " and ", weight.sizes());
  TORCH_CHECK(x.size(1) == weight.size(1), "hcp::conv1d: x has ", x.size(1),
              " channels, weight expects ", weight.size(1));
  return models::conv1d(x, weight, bias.has_value() ? *bias : at::Tensor(), stride, padding,
                        conv_impl_named(std::string(impl)));
}

at::Tensor mish_op(const at::Tensor& x) { return models::mish(x); }

}  // namespace
}  // namespace hcp::models

TORCH_LIBRARY(hcp, m) {
  m.def(
      "conv1d(Tensor x, Tensor weight, Tensor? bias, int stride, int padding, str impl) -> Tensor");
  m.def("mish(Tensor x) -> Tensor");
}

TORCH_LIBRARY_IMPL(hcp, CompositeImplicitAutograd, m) {
  m.impl("conv1d", &hcp::models::conv1d_op);
  m.impl("mish", &hcp::models::mish_op);
}
