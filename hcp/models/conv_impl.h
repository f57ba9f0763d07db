// Which kernels the UNet runs (conv1d_gemm.h, mish.h). Its own header, free of torch and of the
// settings machinery, so that the kernels' shared library (libhcp_ops, torch_ops.h) needs nothing
// of hcp but the kernels themselves.
#pragma once

namespace hcp::models {

/// How the UNet runs its convolutions (conv1d_gemm.h) and Mish (mish.h). `automatic` ("auto")
/// picks the convolution per call by a measured rule; `gemm` is im2col + a matrix product; both
/// take the fused Mish. `aten` is LibTorch's own conv1d and mish: the stock baseline.
enum class ConvImpl { automatic, aten, gemm };

}  // namespace hcp::models
