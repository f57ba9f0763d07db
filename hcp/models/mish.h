// Mish(x) = x tanh(softplus(x)) (Misra 2019), the UNet's activation (DP's nn.Mish), in one fused
// pass forward and one backward (issue 18, docs/benchmarks.md).
//
// LibTorch 1.13's CPU mish runs Sleef's tanh and log1p at about 9 ns per element here, which made
// Mish a quarter of a small-UNet training step. This one uses the identity
//   tanh(log(1 + n)) = n (n + 2) / (n (n + 2) + 2),   n = e^x,
// so one exp (Cephes' polynomial on AVX2) and one division per element, and for the gradient
//   d/dx Mish(x) = tanh(softplus(x)) + x sigmoid(x) (1 - tanh^2(softplus(x)))
//                = w / d + 4 x n (1 + n) / d^2,   w = n (n + 2), d = w + 2.
// For x > 20, Mish(x) = x and its gradient 1 in float32. Against a float64 Mish the forward is
// within 3e-7 relative and the gradient within 3e-7 absolute. Float32 CPU tensors on a CPU with
// AVX2 + FMA take this path; everything else (CUDA, float64, older CPUs) calls torch::mish. The
// backward is not itself differentiable (nothing in hcp takes a second derivative).
// The UNet takes it under `conv_impl: auto | gemm`; `aten`, the stock baseline the benches
// compare against, keeps torch::mish.
#pragma once

#include <torch/torch.h>

#include "hcp/models/conv_impl.h"

namespace hcp::models {

/// Mish(x), differentiable in x; same shape as x, contiguous.
torch::Tensor mish(const torch::Tensor& x);

/// The UNet's Mish for its conv_impl: torch::mish under aten, mish(x) otherwise.
torch::Tensor mish(const torch::Tensor& x, ConvImpl impl);

/// True when mish() runs the fused kernel for float32 CPU tensors on this CPU.
bool fused_mish_available();

}  // namespace hcp::models
