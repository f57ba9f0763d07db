// The UNet's own kernels as TorchScript operators, so that an exported archive runs what the eager
// policy runs (docs/export.md, "Archive kinds"): the skinny kernel and the BLAS path of
// conv1d_gemm.h, and the fused Mish of mish.h.
//
//   hcp::conv1d(Tensor x, Tensor weight, Tensor? bias, int stride, int padding, str impl) -> Tensor
//       models::conv1d with impl "auto" | "gemm" | "aten" (conv1d_gemm.h's rule, per call)
//   hcp::mish(Tensor x) -> Tensor            models::mish (the fused kernel; torch's elsewhere)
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
