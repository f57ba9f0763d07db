// The bfloat16 copy of a float32 weight that the batch-1 kernels stream under `weights: bf16`
// (conv_impl.h): made once per weight tensor and reused while the weight is unchanged, so the
// parameters stay the module's float32 ones (checkpoints, EMA, any batch size) and a batch-1
// forward reads half their bytes.
//
// The copies are kept in one process-wide table keyed by the weight's TensorImpl, each entry with
// a weak reference to it and the storage pointer and version it was made from: an optimizer step,
// an EMA update or a checkpoint load writes the weight in place (a new version), and a freed
// weight's entry is dropped at the next insertion. Thread-safe (the table holds a mutex), so it
// serves the eager UNet and the archive's hcp::conv1d (torch_ops.h) alike.
#pragma once

#include <torch/torch.h>

#include <cstdint>

#include "hcp/models/conv_impl.h"

namespace hcp::models {

/// The bfloat16 copy of `weight` (float32, CPU, contiguous), as a contiguous kBFloat16 tensor of
/// its shape, rounded to nearest even (skinny_gemm.h's to_bfloat16).
at::Tensor bfloat16_copy(const at::Tensor& weight);

/// Whether linear_bf16 takes x: float32 CPU rows, at most kSkinnyMaxColumns of them (the packed
/// FiLM product at batch <= 8), on a CPU with a skinny kernel.
bool linear_bf16_applies(const at::Tensor& x);

/// x [B, in] W^T + b with W [out, in] read as its bfloat16 copy through skinny_gemm_bf16 (the
/// rows of x are the kernel's columns) -> [B, out]; linear_bf16_applies(x) must hold.
at::Tensor linear_bf16(const at::Tensor& x, const at::Tensor& weight, const at::Tensor& bias);

/// x [B, in] W^T + b as the UNet's packed FiLM product runs it, eager (packed_linear.h) and in an
/// archive (hcp::linear, torch_ops.h): with `weights` bf16 and without autograd, linear_bf16 where
/// it applies; else a gemv for one row (OpenBLAS's 1-row sgemm is several times slower) or addmm.
at::Tensor packed_product(const at::Tensor& x, const at::Tensor& weight, const at::Tensor& bias,
                          WeightPrecision weights);

/// Copies the table holds now (for tests).
std::int64_t bfloat16_copies();

}  // namespace hcp::models
