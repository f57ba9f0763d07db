// The UNet's own kernels as TorchScript operators, so that an exported archive runs what the eager
// policy runs (docs/export.md, "Archive kinds"): the skinny kernel and the BLAS path of
// conv1d_gemm.h, and the fused Mish of mish.h.
//
//   hcp::conv1d(Tensor x, Tensor weight, Tensor? bias, int stride, int padding, str impl,
//               str weights="fp32") -> Tensor
//       models::conv1d with impl "auto" | "gemm" | "aten" (conv1d_gemm.h's rule, per call) and
//       weights "fp32" | "bf16" (the skinny kernel on the weight's bfloat16 copy, bf16_weights.h)
//   hcp::mish(Tensor x) -> Tensor            models::mish (the fused kernel; torch's elsewhere)
//   hcp::linear(Tensor x, Tensor weight, Tensor bias, str weights="fp32") -> Tensor
//       the packed FiLM product of packed_linear.h: x W^T + b, a gemv for one row, and with
//       weights "bf16" linear_bf16 (bf16_weights.h) up to 8 rows
//
// They live in one small shared library, libhcp_ops (these kernels and torch_ops.cpp, nothing
// else of hcp), which registers them when it is loaded: hcp's programs link it, a deployment
// links it or loads it (C++: dlopen, Python: torch.ops.load_library). Both are composite
// operators, so they run on any device (off the CPU models::conv1d is aten's) and under autograd.
#pragma once

namespace hcp::models {

/// The operators' namespace, as an archive's code names them (torch.ops.hcp.conv1d).
inline constexpr const char* kTorchOpsNamespace = "hcp";
/// The shared library that registers them.
inline constexpr const char* kTorchOpsLibrary = "libhcp_ops.so";

}  // namespace hcp::models
