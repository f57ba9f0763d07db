#include "hcp/exporting/script_unet.h"

#include <cmath>

#include "hcp/core/settings_io.h"
#include "hcp/models/conv1d_gemm.h"

namespace hcp::exporting {
namespace {

namespace jit = torch::jit;

// How the generated code runs the UNet's convolutions and Mish. In an hcp_ops archive with
// conv_impl auto or gemm, every convolution the eager UNet sends through models::conv1d calls
// torch.ops.hcp.conv1d with the same impl (conv1d_gemm.h's rule, per call: the skinny kernel at
// batch 1), and every Mish torch.ops.hcp.mish, so the archive runs the eager kernels. Otherwise
// (an aten archive, or conv_impl aten) the code is aten's alone, and auto / gemm are followed as
// far as aten ops can: see conv1d_block.
struct UnetKernels {
  models::ConvImpl impl = models::ConvImpl::automatic;
  models::WeightPrecision weights = models::WeightPrecision::fp32;  ///< hcp_ops archives only
  bool ops = false;                                                 ///< torch.ops.hcp

  std::string mish(const std::string& x) const {
    return (ops ? "torch.ops.hcp.mish(" : "torch.mish(") + x + ")";
  }
  /// An hcp::conv1d call on module attributes `w`, `b` (self.impl is the module's conv_impl).
  static std::string conv(const std::string& x, const std::string& w, const std::string& b,
                          int stride, const std::string& padding) {
    return "torch.ops.hcp.conv1d(" + x + ", self." + w + ", self." + b + ", " +
           std::to_string(stride) + ", " + padding + ", self.impl, self.weights)";
  }
};

UnetKernels unet_kernels(const ScriptBuilder& b, const models::UnetSettings& s) {
  return {s.conv_impl, b.weights(),
          b.kernels() == ArchiveKernels::hcp_ops && s.conv_impl != models::ConvImpl::aten};
}

void add_impl(jit::Module& m, const UnetKernels& k) {
  if (!k.ops) return;
  add_str(m, "impl", enum_name(k.impl));
  add_str(m, "weights", enum_name(k.weights));
}

// Conv1d(k, padding k / 2) -> GroupNorm -> Mish (models::Conv1dBlock; "block.0" conv, "block.1"
// norm). GroupNorm's eps is LibTorch's default, 1e-5.
constexpr const char* kConv1dBlock = R"JIT(
def forward(self, x: Tensor) -> Tensor:
    x = torch.conv1d(x, self.conv_weight, self.conv_bias, [1], [self.padding])
    x = torch.group_norm(x, self.groups, self.norm_weight, self.norm_bias, 1e-05, True)
    return torch.mish(x)
)JIT";

// The same through hcp's operators (an hcp_ops archive).
constexpr const char* kConv1dBlockOps = R"JIT(
def forward(self, x: Tensor) -> Tensor:
    x = torch.ops.hcp.conv1d(x, self.conv_weight, self.conv_bias, 1, self.padding, self.impl, self.weights)
    x = torch.group_norm(x, self.groups, self.norm_weight, self.norm_bias, 1e-05, True)
    return torch.ops.hcp.mish(x)
)JIT";

// models/conv1d_gemm.h's BLAS path in aten ops (pad, unfold, addmm) from x [B, C, T] into y, each
// line indented by `indent`: what the gemm and auto blocks share.
std::string gemm_conv_lines(const std::string& indent) {
  return indent +
         "cols = torch.constant_pad_nd(x, [self.padding, self.padding]).unfold(2, self.kernel, "
         "1)\n" +
         indent + "cols = cols.permute(0, 2, 1, 3).reshape(b * t, -1)\n" + indent +
         "w = self.conv_weight.reshape(self.conv_weight.size(0), -1)\n" + indent +
         "y = torch.addmm(self.conv_bias, cols, w.t()).view(b, t, -1).permute(0, 2, 1)\n";
}

constexpr const char* kBlockHead = R"JIT(
def forward(self, x: Tensor) -> Tensor:
    b = x.size(0)
    t = x.size(2)
)JIT";
constexpr const char* kNormMish =
    R"JIT(    y = torch.group_norm(y, self.groups, self.norm_weight, self.norm_bias, 1e-05, True)
    return torch.mish(y)
)JIT";

// An aten archive with conv_impl: gemm, so that it runs the product the eager policy's BLAS path
// runs.
std::string conv1d_block_gemm_source() { return kBlockHead + gemm_conv_lines("    ") + kNormMish; }

// An aten archive with conv_impl: auto, as far as aten ops can follow it: eager auto's BLAS rule
// (conv1d_gemm.h), the gemm path for a layer of >= kBlasMinWeights weights at <= kBlasMaxColumns
// columns (B x T), and aten's conv1d otherwise. Eager auto's skinny kernel is not an aten op:
// where it runs (<= 8 columns) the archive takes the BLAS path on the large layers and conv1d on
// the others. Only the large blocks get this type (auto_blas_block); `gemm_columns` is
// kBlasMaxColumns.
std::string conv1d_block_auto_source() {
  return std::string(kBlockHead) + "    if b * t <= self.gemm_columns:\n" +
         gemm_conv_lines("        ") +
         "    else:\n"
         "        y = torch.conv1d(x, self.conv_weight, self.conv_bias, [1], [self.padding])\n" +
         kNormMish;
}

// Whether auto's BLAS rule can take this block's conv (>= kBlasMinWeights weights) in an aten
// archive; the other blocks of auto export as aten's, without the branch.
bool auto_blas_block(TensorSource t, const UnetKernels& k) {
  return !k.ops && k.impl == models::ConvImpl::automatic &&
         t.peek("block.0.weight").numel() >= models::kBlasMinWeights;
}

jit::Module conv1d_block(ScriptBuilder& b, TensorSource t, std::int64_t kernel, std::int64_t groups,
                         const UnetKernels& k) {
  const bool gemm = !k.ops && k.impl == models::ConvImpl::gemm;
  const bool automatic = auto_blas_block(t, k);
  jit::Module m = b.instance(k.ops       ? "Conv1dBlockOps"
                             : gemm      ? "Conv1dBlockGemm"
                             : automatic ? "Conv1dBlockAuto"
                                         : "Conv1dBlock");
  const torch::Tensor weight = t.take("block.0.weight");
  add_parameter(m, "conv_weight", weight);
  add_parameter(m, "conv_bias", t.take("block.0.bias"));
  add_parameter(m, "norm_weight", t.take("block.1.weight"));
  add_parameter(m, "norm_bias", t.take("block.1.bias"));
  add_int(m, "padding", kernel / 2);
  add_int(m, "groups", groups);
  add_impl(m, k);
  if (gemm || automatic) add_int(m, "kernel", kernel);
  if (automatic) add_int(m, "gemm_columns", models::kBlasMaxColumns);
  b.define_once(m, k.ops       ? std::string(kConv1dBlockOps)
                   : gemm      ? conv1d_block_gemm_source()
                   : automatic ? conv1d_block_auto_source()
                               : std::string(kConv1dBlock));
  return m;
}

// Every residual block's FiLM Linear, packed in forward order into one product, as the eager
// UNet's PackedLinear (models/packed_linear.h): the blocks take their slice of its result.
struct FilmPack {
  std::vector<torch::Tensor> weights, biases;
  std::int64_t width = 0;

  /// Appends a block's Linear; returns its slice as "film.narrow(1, offset, width)".
  std::string add(TensorSource t) {
    weights.push_back(t.take("cond_encoder.1.weight"));
    biases.push_back(t.take("cond_encoder.1.bias"));
    const std::int64_t offset = width, rows = weights.back().size(0);
    width += rows;
    return "film.narrow(1, " + std::to_string(offset) + ", " + std::to_string(rows) + ")";
  }
};

// FiLM residual block (models::ConditionalResidualBlock1D::forward_embedded): scale * h + bias,
// or h + bias, with the block's FiLM embedding [B, 2C or C] given.
std::string residual_block_source(bool projection, bool gemm, const UnetKernels& k) {
  std::string s = R"JIT(
def forward(self, x: Tensor, embed: Tensor) -> Tensor:
    out = self.block0.forward(x)
    embed = embed.unsqueeze(-1)
    if self.film:
        scale = embed.narrow(1, 0, self.channels)
        bias = embed.narrow(1, self.channels, self.channels)
        out = torch.addcmul(bias, scale, out)
    else:
        out = out + embed
    out = self.block1.forward(out)
)JIT";
  if (!projection) return s + "    return out + x\n";
  if (k.ops)
    return s + "    return out + " + k.conv("x", "residual_weight", "residual_bias", 1, "0") + "\n";
  if (!gemm)
    return s + "    return out + torch.conv1d(x, self.residual_weight, self.residual_bias)\n";
  return s + R"JIT(    cols = x.transpose(1, 2).reshape(-1, x.size(1))
    y = torch.addmm(self.residual_bias, cols, self.residual_weight.squeeze(2).t())
    return out + y.view(x.size(0), x.size(2), -1).permute(0, 2, 1)
)JIT";
}

jit::Module residual_block(ScriptBuilder& b, TensorSource t, std::int64_t in, std::int64_t out,
                           const models::UnetSettings& s, const UnetKernels& k) {
  const bool projection = in != out;
  // An aten archive's 1x1 projection: gemm's product, or auto's pointwise rule (>= kBlasMinWeights
  // / 4 weights, any columns), else conv1d.
  const bool automatic = !k.ops && k.impl == models::ConvImpl::automatic;
  const bool gemm =
      !k.ops && (k.impl == models::ConvImpl::gemm ||
                 (automatic && projection && in * out >= models::kBlasMinWeights / 4));
  // A class per combination of its blocks' classes: an aten archive's auto blocks are
  // Conv1dBlockAuto ("B") or Conv1dBlock ("C") each, by size.
  std::string variant = k.ops ? "Ops" : "";
  if (automatic) {
    variant = std::string("Auto") + (auto_blas_block(t.under("blocks.0."), k) ? "B" : "C") +
              (auto_blas_block(t.under("blocks.1."), k) ? "B" : "C");
  }
  const std::string type =
      std::string(projection ? "ConditionalResidualBlock1DProj" : "ConditionalResidualBlock1D") +
      variant + (gemm ? "Gemm" : "");
  jit::Module m = b.instance(type);
  m.register_module("block0", conv1d_block(b, t.under("blocks.0."), s.kernel_size, s.n_groups, k));
  m.register_module("block1", conv1d_block(b, t.under("blocks.1."), s.kernel_size, s.n_groups, k));
  if (projection) {
    add_parameter(m, "residual_weight", t.take("residual_conv.weight"));
    add_parameter(m, "residual_bias", t.take("residual_conv.bias"));
  }
  add_int(m, "channels", out);
  add_bool(m, "film", s.cond_predict_scale);
  add_impl(m, k);
  b.define_once(m, residual_block_source(projection, gemm, k));
  return m;
}

// The step encoder and the packed FiLM product: SinusoidalPosEmb's frequencies exactly as the
// eager module computes them (float64, then the sample dtype), Linear -> Mish -> Linear, then
// Mish(cond) once and all blocks' FiLM Linears in one product (a gemv at batch 1, as eager).
std::string unet_head_source(const UnetKernels& k, bool global_cond) {
  std::string src = R"JIT(
def forward(self, sample: Tensor, timestep: Tensor, global_cond: Tensor) -> Tensor:
    t = timestep.to(sample.dtype).expand([sample.size(0)])
    emb = t.unsqueeze(1) * self.step_freqs
    emb = torch.cat([emb.sin(), emb.cos()], -1)
    emb = torch.linear(emb, self.step_weight1, self.step_bias1)
)JIT";
  src += "    cond = torch.linear(" + k.mish("emb") + ", self.step_weight2, self.step_bias2)\n";
  if (global_cond) src += "    cond = torch.cat([cond, global_cond], -1)\n";
  src += "    cond = " + k.mish("cond") + "\n";
  if (k.ops) {
    return src +
           "    film = torch.ops.hcp.linear(cond, self.film_weight, self.film_bias, "
           "self.weights)\n" +
           "    x = sample.transpose(1, 2)\n";
  }
  src += R"JIT(    if cond.size(0) == 1:
        film = torch.addmv(self.film_bias, self.film_weight, cond[0]).unsqueeze(0)
    else:
        film = torch.addmm(self.film_bias, cond, self.film_weight.t())
    x = sample.transpose(1, 2)
)JIT";
  return src;
}

}  // namespace

jit::Module script_unet(ScriptBuilder& b, TensorSource t, const models::UnetSettings& s,
                        std::int64_t input_dim, std::int64_t global_cond_dim) {
  const UnetKernels k = unet_kernels(b, s);
  jit::Module m = b.instance(k.ops ? "ConditionalUnet1DOps" : "ConditionalUnet1D");
  const std::int64_t half = s.diffusion_step_embed_dim / 2;
  const double step = std::log(10000.0) / static_cast<double>(half - 1);
  add_buffer(m, "step_freqs",
             torch::exp(torch::arange(half, torch::kFloat64) * -step).to(torch::kFloat32).unsqueeze(0));
  add_parameter(m, "step_weight1", t.take("diffusion_step_encoder.1.weight"));
  add_parameter(m, "step_bias1", t.take("diffusion_step_encoder.1.bias"));
  add_parameter(m, "step_weight2", t.take("diffusion_step_encoder.3.weight"));
  add_parameter(m, "step_bias2", t.take("diffusion_step_encoder.3.bias"));
  add_impl(m, k);

  std::vector<std::int64_t> dims{input_dim};
  dims.insert(dims.end(), s.down_dims.begin(), s.down_dims.end());
  const std::size_t levels = s.down_dims.size();
  FilmPack film;
  std::string src = unet_head_source(k, global_cond_dim > 0);
  auto block = [&](const std::string& name, const std::string& eager, std::int64_t in,
                   std::int64_t out) {
    m.register_module(name, residual_block(b, t.under(eager), in, out, s, k));
    src += "    x = self." + name + ".forward(x, " + film.add(t.under(eager)) + ")\n";
  };
  for (std::size_t i = 0; i < levels; ++i) {
    const std::string name = "down" + std::to_string(i);
    const std::string eager = "down_modules." + std::to_string(i) + ".";
    block(name + "_res0", eager + "0.", dims[i], dims[i + 1]);
    block(name + "_res1", eager + "1.", dims[i + 1], dims[i + 1]);
    src += "    skip" + std::to_string(i) + " = x\n";
    if (i + 1 < levels) {  // Downsample1d: Conv1d(d, d, 3, stride 2, padding 1)
      add_parameter(m, name + "_down_weight", t.take(eager + "2.conv.weight"));
      add_parameter(m, name + "_down_bias", t.take(eager + "2.conv.bias"));
      src += "    x = " +
             (k.ops ? k.conv("x", name + "_down_weight", name + "_down_bias", 2, "1")
                    : "torch.conv1d(x, self." + name + "_down_weight, self." + name +
                          "_down_bias, [2], [1])") +
             "\n";
    }
  }
  for (int j = 0; j < 2; ++j) {
    block("mid" + std::to_string(j), "mid_modules." + std::to_string(j) + ".", dims.back(),
          dims.back());
  }
  // Up levels over reversed(levels[1:]), each consuming the skip of the matching down level.
  std::size_t up = 0;
  for (std::size_t i = levels - 1; i >= 1; --i, ++up) {
    const std::string name = "up" + std::to_string(up);
    const std::string eager = "up_modules." + std::to_string(up) + ".";
    src += "    x = torch.cat([x, skip" + std::to_string(i) + "], 1)\n";
    block(name + "_res0", eager + "0.", 2 * dims[i + 1], dims[i]);
    block(name + "_res1", eager + "1.", dims[i], dims[i]);
    add_parameter(m, name + "_up_weight", t.take(eager + "2.conv.weight"));
    add_parameter(m, name + "_up_bias", t.take(eager + "2.conv.bias"));
    // Upsample1d: ConvTranspose1d(d, d, 4, stride 2, padding 1), aten's in eager too.
    src += "    x = torch.conv_transpose1d(x, self." + name + "_up_weight, self." + name +
           "_up_bias, [2], [1], [0], 1, [1])\n";
  }
  add_parameter(m, "film_weight", torch::cat(film.weights));  // [sum 2C, cond_dim]
  add_parameter(m, "film_bias", torch::cat(film.biases));
  m.register_module("final_block", conv1d_block(b, t.under("final_conv.0."), s.kernel_size, 8, k));
  add_parameter(m, "final_weight", t.take("final_conv.1.weight"));
  add_parameter(m, "final_bias", t.take("final_conv.1.bias"));
  src += "    x = self.final_block.forward(x)\n";
  src += "    x = " +
         (k.ops ? k.conv("x", "final_weight", "final_bias", 1, "0")
                : std::string("torch.conv1d(x, self.final_weight, self.final_bias)")) +
         "\n";
  src += "    return x.transpose(1, 2)\n";
  b.define_once(m, src);
  return m;
}

}  // namespace hcp::exporting
