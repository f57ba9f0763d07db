#include "hcp/models/conv1d_gemm.h"

#include <ATen/Parallel.h>

#include "hcp/models/bf16_weights.h"
#include "hcp/models/conv_rule.h"
#include "hcp/models/cpu_isa.h"
#include "hcp/models/skinny_gemm.h"

namespace hcp::models {
namespace {

std::int64_t output_length(std::int64_t T, std::int64_t k, std::int64_t stride, std::int64_t padding) {
  return (T + 2 * padding - k) / stride + 1;
}

bool needs_grad(const torch::Tensor& x, const torch::Tensor& weight) {
  return torch::GradMode::is_enabled() && (x.requires_grad() || weight.requires_grad());
}

std::int64_t columns(const torch::Tensor& x, const torch::Tensor& weight, std::int64_t stride,
                     std::int64_t padding) {
  return x.size(0) * output_length(x.size(2), weight.size(2), stride, padding);
}

bool skinny_eligible(const torch::Tensor& x, const torch::Tensor& weight, std::int64_t stride,
                     std::int64_t padding, std::int64_t max_columns = kSkinnyMaxColumns) {
  if (needs_grad(x, weight) || !skinny_gemm_available()) return false;
  if (!x.device().is_cpu() || x.scalar_type() != torch::kFloat32 ||
      weight.scalar_type() != torch::kFloat32 || x.dim() != 3) {
    return false;
  }
  const std::int64_t n = columns(x, weight, stride, padding);
  return n >= 1 && n <= max_columns;
}

// im2col in one pass: cols[b T_out + t, c k + j] = x[b, c, t stride - padding + j] (0 outside).
torch::Tensor im2col_rows(const torch::Tensor& x, std::int64_t k, std::int64_t stride,
                          std::int64_t padding, std::int64_t t_out) {
  const torch::Tensor xc = x.contiguous();
  const std::int64_t B = xc.size(0), C = xc.size(1), T = xc.size(2);
  torch::Tensor cols = torch::empty({B * t_out, C * k}, xc.options());
  const float* src = xc.data_ptr<float>();
  float* dst = cols.data_ptr<float>();
  at::parallel_for(0, B, 1, [&](std::int64_t b0, std::int64_t b1) {
    for (std::int64_t b = b0; b < b1; ++b) {
      for (std::int64_t t = 0; t < t_out; ++t) {
        float* row = dst + (b * t_out + t) * C * k;
        const std::int64_t start = t * stride - padding;
        for (std::int64_t c = 0; c < C; ++c) {
          const float* line = src + (b * C + c) * T;
          for (std::int64_t j = 0; j < k; ++j) {
            const std::int64_t s = start + j;
            row[c * k + j] = (s >= 0 && s < T) ? line[s] : 0.0f;
          }
        }
      }
    }
  });
  return cols;
}

// The adjoint of im2col_rows: grad_x[b, c, t stride - padding + j] += cols[b T_out + t, c k + j].
torch::Tensor col2im_rows(const torch::Tensor& cols_in, std::int64_t B, std::int64_t C, std::int64_t T,
                          std::int64_t k, std::int64_t stride, std::int64_t padding,
                          std::int64_t t_out) {
  const torch::Tensor cols = cols_in.contiguous();
  torch::Tensor x = torch::zeros({B, C, T}, cols.options());
  const float* src = cols.data_ptr<float>();
  float* dst = x.data_ptr<float>();
  at::parallel_for(0, B, 1, [&](std::int64_t b0, std::int64_t b1) {
    for (std::int64_t b = b0; b < b1; ++b) {
      for (std::int64_t t = 0; t < t_out; ++t) {
        const float* row = src + (b * t_out + t) * C * k;
        const std::int64_t start = t * stride - padding;
        for (std::int64_t c = 0; c < C; ++c) {
          float* line = dst + (b * C + c) * T;
          for (std::int64_t j = 0; j < k; ++j) {
            const std::int64_t s = start + j;
            if (s >= 0 && s < T) line[s] += row[c * k + j];
          }
        }
      }
    }
  });
  return x;
}

// The BLAS path with its own backward: three large matrix products per convolution (output,
// weight gradient, input gradient) and the im2col / col2im loops. LibTorch's slow_conv2d instead
// runs one small product per batch element, and unfold's generic backward is slower still.
class Conv1dGemmFunction : public torch::autograd::Function<Conv1dGemmFunction> {
 public:
  static torch::Tensor forward(torch::autograd::AutogradContext* ctx, const torch::Tensor& x,
                               const torch::Tensor& weight, const torch::Tensor& bias,
                               std::int64_t stride, std::int64_t padding) {
    const std::int64_t B = x.size(0), C = x.size(1), T = x.size(2);
    const std::int64_t c_out = weight.size(0), k = weight.size(2);
    const std::int64_t t_out = output_length(T, k, stride, padding);
    const torch::Tensor cols = im2col_rows(x, k, stride, padding, t_out);  // [N, C k]
    const torch::Tensor w = weight.reshape({c_out, C * k});
    const bool has_bias = bias.numel() > 0;  // an empty tensor stands for "no bias"
    const torch::Tensor rows = has_bias ? torch::addmm(bias, cols, w.t()) : torch::mm(cols, w.t());
    ctx->save_for_backward({cols, weight});
    ctx->saved_data["B"] = B;
    ctx->saved_data["T"] = T;
    ctx->saved_data["stride"] = stride;
    ctx->saved_data["padding"] = padding;
    ctx->saved_data["bias"] = has_bias;
    return rows.view({B, t_out, c_out}).permute({0, 2, 1}).contiguous();
  }

  static torch::autograd::tensor_list backward(torch::autograd::AutogradContext* ctx,
                                               torch::autograd::tensor_list grads) {
    const auto saved = ctx->get_saved_variables();
    const torch::Tensor& cols = saved[0];
    const torch::Tensor& weight = saved[1];
    const std::int64_t B = ctx->saved_data["B"].toInt(), T = ctx->saved_data["T"].toInt();
    const std::int64_t stride = ctx->saved_data["stride"].toInt();
    const std::int64_t padding = ctx->saved_data["padding"].toInt();
    const std::int64_t c_out = weight.size(0), C = weight.size(1), k = weight.size(2);
    const std::int64_t t_out = grads[0].size(2);
    const torch::Tensor g = grads[0].permute({0, 2, 1}).reshape({B * t_out, c_out});  // [N, C_out]
    torch::Tensor grad_x, grad_w, grad_b;
    if (ctx->needs_input_grad(0)) {
      grad_x = col2im_rows(torch::mm(g, weight.reshape({c_out, C * k})), B, C, T, k, stride, padding, t_out);
    }
    if (ctx->needs_input_grad(1)) grad_w = torch::mm(g.t(), cols).view_as(weight);
    if (ctx->saved_data["bias"].toBool() && ctx->needs_input_grad(2)) grad_b = g.sum(0);
    return {grad_x, grad_w, grad_b, torch::Tensor(), torch::Tensor()};
  }
};

torch::Tensor conv1d_skinny(const torch::Tensor& x, const torch::Tensor& weight,
                            const torch::Tensor& bias, std::int64_t stride, std::int64_t padding,
                            bool bf16) {
  const std::int64_t B = x.size(0), c_out = weight.size(0), k = weight.size(2);
  const std::int64_t t_out = output_length(x.size(2), k, stride, padding);
  const torch::Tensor cols = im2col_rows(x, k, stride, padding, t_out);  // [N, C_in k]
  const torch::Tensor w = weight.contiguous();                           // [C_out, C_in k]
  const torch::Tensor w16 = bf16 ? bfloat16_copy(w) : torch::Tensor();
  const torch::Tensor b = bias.defined() ? bias.contiguous() : torch::Tensor();
  const std::int64_t N = B * t_out, K = cols.size(1);
  torch::Tensor out = torch::empty({c_out, N}, x.options());
  const float* A = w.data_ptr<float>();
  const float* Bt = cols.data_ptr<float>();
  const float* bias_ptr = b.defined() ? b.data_ptr<float>() : nullptr;
  float* C = out.data_ptr<float>();
  // Row blocks of about 1 MB of weights each, spread over LibTorch's intra-op threads.
  const std::int64_t grain = std::max<std::int64_t>(2, (std::int64_t{1} << 18) / std::max<std::int64_t>(K, 1));
  const auto* A16 = bf16 ? reinterpret_cast<const std::uint16_t*>(w16.data_ptr()) : nullptr;
  at::parallel_for(0, c_out, bf16 ? 2 * grain : grain, [&](std::int64_t begin, std::int64_t end) {
    if (bf16) {
      skinny_gemm_bf16(A16, Bt, bias_ptr, C, c_out, N, K, begin, end);
    } else {
      skinny_gemm(A, Bt, bias_ptr, C, c_out, N, K, begin, end);
    }
  });
  if (B == 1) return out.view({1, c_out, t_out});
  return out.view({c_out, B, t_out}).permute({1, 0, 2}).contiguous();
}

torch::Tensor conv1d_blas(const torch::Tensor& x, const torch::Tensor& weight,
                          const torch::Tensor& bias, std::int64_t stride, std::int64_t padding) {
  const bool cpu_float = x.device().is_cpu() && x.scalar_type() == torch::kFloat32 &&
                         weight.scalar_type() == torch::kFloat32 &&
                         (!bias.defined() || bias.scalar_type() == torch::kFloat32);
  if (cpu_float) {
    // Function::apply takes defined tensors only: no bias travels as an empty one.
    const torch::Tensor b = bias.defined() ? bias : torch::empty({0}, weight.options());
    return Conv1dGemmFunction::apply(x, weight, b, stride, padding);
  }
  // Elsewhere (CUDA, float64) the same product through aten's differentiable ops.
  const std::int64_t B = x.size(0), c_in = x.size(1), c_out = weight.size(0), k = weight.size(2);
  const std::int64_t t_out = output_length(x.size(2), k, stride, padding);
  const torch::Tensor w = weight.reshape({c_out, c_in * k});
  torch::Tensor cols;  // [B T_out, C_in k]
  if (k == 1 && stride == 1 && padding == 0) {
    cols = x.transpose(1, 2).reshape({B * t_out, c_in});
  } else {
    const torch::Tensor xp = padding > 0 ? torch::constant_pad_nd(x, {padding, padding}) : x;
    cols = xp.unfold(2, k, stride).permute({0, 2, 1, 3}).reshape({B * t_out, c_in * k});
  }
  const torch::Tensor y = bias.defined() ? torch::addmm(bias, cols, w.t()) : torch::mm(cols, w.t());
  return y.view({B, t_out, c_out}).permute({0, 2, 1}).contiguous();
}

}  // namespace

namespace {

// The conv_rule.h shape of one call.
ConvShape shape_of(const torch::Tensor& x, const torch::Tensor& weight, std::int64_t stride,
                   std::int64_t padding) {
  ConvShape shape;
  shape.batch = x.size(0);
  shape.c_in = x.size(1);
  shape.c_out = weight.size(0);
  shape.kernel = weight.size(2);
  shape.stride = stride;
  shape.padding = padding;
  shape.length = x.size(2);
  return shape;
}

// The path on float32 weights.
ConvPath fp32_path(const torch::Tensor& x, const torch::Tensor& weight, std::int64_t stride,
                   std::int64_t padding, ConvImpl impl) {
  if (impl == ConvImpl::aten) return ConvPath::aten;
  const bool skinny = skinny_eligible(x, weight, stride, padding);
  if (impl == ConvImpl::gemm) return skinny ? ConvPath::gemm_skinny : ConvPath::gemm_blas;
  // auto: the rule of conv_rule.h. It was measured on CPUs: elsewhere (CUDA) auto keeps aten's
  // convolution (cuDNN) until a GPU measurement says otherwise.
  if (!x.device().is_cpu()) return ConvPath::aten;
  return auto_conv_path(shape_of(x, weight, stride, padding), needs_grad(x, weight), skinny,
                        cpu_isa());
}

}  // namespace

ConvPath conv1d_path(const torch::Tensor& x, const torch::Tensor& weight, std::int64_t stride,
                     std::int64_t padding, ConvImpl impl, WeightPrecision weights) {
  const ConvPath path = fp32_path(x, weight, stride, padding, impl);
  if (weights != WeightPrecision::bf16 || impl == ConvImpl::aten) return path;
  // bf16: the skinny kernel wherever float32's rule takes it, and up to kSkinnyMaxColumnsBf16
  // columns on the layers it would take at fewer.
  const bool wide =
      skinny_eligible(x, weight, stride, padding, kSkinnyMaxColumnsBf16) &&
      (impl == ConvImpl::gemm || skinny_worthwhile(shape_of(x, weight, stride, padding)));
  return path == ConvPath::gemm_skinny || wide ? ConvPath::gemm_skinny_bf16 : path;
}

torch::Tensor conv1d(const torch::Tensor& x, const torch::Tensor& weight, const torch::Tensor& bias,
                     std::int64_t stride, std::int64_t padding, ConvImpl impl,
                     WeightPrecision weights) {
  switch (conv1d_path(x, weight, stride, padding, impl, weights)) {
    case ConvPath::gemm_skinny:
      return conv1d_skinny(x, weight, bias, stride, padding, false);
    case ConvPath::gemm_skinny_bf16:
      return conv1d_skinny(x, weight, bias, stride, padding, true);
    case ConvPath::gemm_blas:
      return conv1d_blas(x, weight, bias, stride, padding);
    case ConvPath::aten:
      break;
  }
  return torch::conv1d(x, weight, bias, stride, padding);
}

}  // namespace hcp::models
