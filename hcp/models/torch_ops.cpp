#include "hcp/models/torch_ops.h"

#include <torch/library.h>

#include <string>

#include "hcp/models/bf16_weights.h"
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

WeightPrecision precision_named(const std::string& name) {
  TORCH_CHECK(name == "fp32" || name == "bf16", "hcp::conv1d: weights must be fp32 or bf16, got '",
              name, "'");
  return name == "bf16" ? WeightPrecision::bf16 : WeightPrecision::fp32;
}

at::Tensor conv1d_op(const at::Tensor& x, const at::Tensor& weight,
                     const c10::optional<at::Tensor>& bias, std::int64_t stride,
                     std::int64_t padding, c10::string_view impl, c10::string_view weights) {
  TORCH_CHECK(x.dim() == 3 && weight.dim() == 3, "hcp::conv1d: x [B, C_in, T] and weight [C_out, ",
              "C_in, k] expected, got ", x.sizes(), " and ", weight.sizes());
  TORCH_CHECK(x.size(1) == weight.size(1), "hcp::conv1d: x has ", x.size(1),
              " channels, weight expects ", weight.size(1));
  return models::conv1d(x, weight, bias.has_value() ? *bias : at::Tensor(), stride, padding,
                        conv_impl_named(std::string(impl)), precision_named(std::string(weights)));
}

at::Tensor mish_op(const at::Tensor& x) { return models::mish(x); }

// The UNet's packed FiLM product (packed_linear.h, bf16_weights.h's packed_product).
at::Tensor linear_op(const at::Tensor& x, const at::Tensor& weight, const at::Tensor& bias,
                     c10::string_view weights) {
  return packed_product(x, weight, bias, precision_named(std::string(weights)));
}

}  // namespace
}  // namespace hcp::models

TORCH_LIBRARY(hcp, m) {
  m.def(
      "conv1d(Tensor x, Tensor weight, Tensor? bias, int stride, int padding, str impl, "
      "str weights=\"fp32\") -> Tensor");
  m.def("mish(Tensor x) -> Tensor");
  m.def("linear(Tensor x, Tensor weight, Tensor bias, str weights=\"fp32\") -> Tensor");
}

TORCH_LIBRARY_IMPL(hcp, CompositeImplicitAutograd, m) {
  m.impl("conv1d", &hcp::models::conv1d_op);
  m.impl("mish", &hcp::models::mish_op);
  m.impl("linear", &hcp::models::linear_op);
}
