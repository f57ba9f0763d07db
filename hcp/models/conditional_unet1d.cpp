#include "hcp/models/conditional_unet1d.h"

#include <cmath>
#include <string>

#include "hcp/core/error.h"
#include "hcp/models/conv1d_gemm.h"
#include "hcp/models/mish.h"
#include "hcp/models/skinny_gemm.h"

namespace hcp::models {
namespace nn = torch::nn;

// ---- SinusoidalPosEmb (DP positional_embedding.py) ----------------------------------------------

SinusoidalPosEmbImpl::SinusoidalPosEmbImpl(int64_t dim) : dim_(dim) {
  HCP_CHECK(dim >= 4 && dim % 2 == 0, "step embedding dim must be even and >= 4, got " << dim);
}

torch::Tensor SinusoidalPosEmbImpl::forward(const torch::Tensor& t) {
  HCP_CHECK(t.dim() == 1, "SinusoidalPosEmb expects timesteps [B], got " << t.sizes());
  const auto dtype = t.is_floating_point() ? t.scalar_type() : torch::kFloat32;
  if (!freqs_.defined() || freqs_.scalar_type() != dtype || freqs_.device() != t.device()) {
    const int64_t half = dim_ / 2;
    const double step = std::log(10000.0) / static_cast<double>(half - 1);
    // freq_i = exp(-i ln(10000) / (half - 1)), i = 0 .. half-1, computed in double   [1, half]
    freqs_ = torch::exp(torch::arange(half, torch::kFloat64) * -step)
                 .to(torch::TensorOptions().dtype(dtype).device(t.device()))
                 .unsqueeze(0);
  }
  const torch::Tensor args = t.to(dtype).unsqueeze(1) * freqs_;  // [B, half]
  return torch::cat({args.sin(), args.cos()}, /*dim=*/-1);       // [B, dim]
}

// ---- Conv1dBlock, Downsample1d, Upsample1d (DP conv1d_components.py) ----------------------------

Conv1dBlockImpl::Conv1dBlockImpl(int64_t in_channels, int64_t out_channels, int64_t kernel_size,
                                 int64_t n_groups, ConvImpl conv_impl)
    : conv_impl_(conv_impl) {
  HCP_CHECK(out_channels % n_groups == 0, "GroupNorm: " << out_channels
                                                        << " channels are not divisible by "
                                                        << n_groups << " groups");
  conv_ = nn::Conv1d(
      nn::Conv1dOptions(in_channels, out_channels, kernel_size).padding(kernel_size / 2));
  norm_ = nn::GroupNorm(nn::GroupNormOptions(n_groups, out_channels));
  // "block" = Sequential(conv, norm, mish) for DP's parameter names; forward calls the parts.
  register_module("block", nn::Sequential(conv_, norm_, nn::Mish()));
}

torch::Tensor Conv1dBlockImpl::forward(const torch::Tensor& x) {
  const int64_t padding = conv_->weight.size(2) / 2;
  return models::mish(
      norm_->forward(conv1d(x, conv_->weight, conv_->bias, 1, padding, conv_impl_, weights_)),
      conv_impl_);
}

Downsample1dImpl::Downsample1dImpl(int64_t dim, ConvImpl conv_impl) : conv_impl_(conv_impl) {
  conv_ = register_module("conv", nn::Conv1d(nn::Conv1dOptions(dim, dim, 3).stride(2).padding(1)));
}

torch::Tensor Downsample1dImpl::forward(const torch::Tensor& x) {
  return conv1d(x, conv_->weight, conv_->bias, 2, 1, conv_impl_, weights_);
}

Upsample1dImpl::Upsample1dImpl(int64_t dim) {
  conv_ = register_module(
      "conv", nn::ConvTranspose1d(nn::ConvTranspose1dOptions(dim, dim, 4).stride(2).padding(1)));
}

torch::Tensor Upsample1dImpl::forward(const torch::Tensor& x) { return conv_->forward(x); }

// ---- ConditionalResidualBlock1D -----------------------------------------------------------------

ConditionalResidualBlock1DImpl::ConditionalResidualBlock1DImpl(
    int64_t in_channels, int64_t out_channels, int64_t cond_dim, int64_t kernel_size,
    int64_t n_groups, bool cond_predict_scale, ConvImpl conv_impl)
    : out_channels_(out_channels), cond_predict_scale_(cond_predict_scale), conv_impl_(conv_impl) {
  block0_ = Conv1dBlock(in_channels, out_channels, kernel_size, n_groups, conv_impl);
  block1_ = Conv1dBlock(out_channels, out_channels, kernel_size, n_groups, conv_impl);
  nn::ModuleList blocks;
  blocks->push_back(block0_);
  blocks->push_back(block1_);
  register_module("blocks", blocks);
  // FiLM (https://arxiv.org/abs/1709.07871): per-channel scale and bias, or bias only.
  const int64_t cond_channels = cond_predict_scale ? 2 * out_channels : out_channels;
  cond_linear_ = nn::Linear(cond_dim, cond_channels);
  cond_encoder_ = register_module("cond_encoder", nn::Sequential(nn::Mish(), cond_linear_));
  if (in_channels != out_channels) {
    residual_conv_ = register_module("residual_conv",
                                     nn::Conv1d(nn::Conv1dOptions(in_channels, out_channels, 1)));
  }
}

torch::Tensor ConditionalResidualBlock1DImpl::forward(const torch::Tensor& x,
                                                      const torch::Tensor& cond) {
  return forward_embedded(x, cond_encoder_->forward(cond));
}

torch::Tensor ConditionalResidualBlock1DImpl::forward_embedded(const torch::Tensor& x,
                                                               const torch::Tensor& film) {
  torch::Tensor out = block0_->forward(x);         // [B, C, T]
  const torch::Tensor embed = film.unsqueeze(-1);  // [B, 2C or C, 1]
  if (cond_predict_scale_) {
    // DP reshapes to [B, 2, C, 1]: channel block 0 is the scale, block 1 the bias.
    const torch::Tensor scale = embed.narrow(1, 0, out_channels_);
    const torch::Tensor bias = embed.narrow(1, out_channels_, out_channels_);
    out = torch::addcmul(bias, scale, out);  // scale * out + bias
  } else {
    out = out + embed;
  }
  out = block1_->forward(out);
  if (!residual_conv_) return out + x;
  return out + conv1d(x, residual_conv_->weight, residual_conv_->bias, 1, 0, conv_impl_, weights_);
}

void ConditionalResidualBlock1DImpl::set_weights(WeightPrecision weights) {
  weights_ = weights;
  block0_->set_weights(weights);
  block1_->set_weights(weights);
}

// ---- ConditionalUnet1D --------------------------------------------------------------------------

namespace {

// Refuses U-Net settings that cannot be built (before any module is made).
void check_unet_settings(int64_t input_dim, int64_t global_cond_dim, const UnetSettings& settings) {
  if (input_dim < 1) throw ConfigError("ConditionalUnet1D: input_dim must be >= 1");
  if (global_cond_dim < 0) throw ConfigError("ConditionalUnet1D: global_cond_dim must be >= 0");
  if (settings.down_dims.empty()) throw ConfigError("ConditionalUnet1D: down_dims is empty");
  if (settings.n_groups < 1) throw ConfigError("ConditionalUnet1D: n_groups must be >= 1");
  // padding k / 2 keeps the horizon only for odd kernels (DP's 5; an even one breaks the skips).
  if (settings.kernel_size < 1 || settings.kernel_size % 2 == 0) {
    throw ConfigError("ConditionalUnet1D: kernel_size must be odd, got " +
                      std::to_string(settings.kernel_size));
  }
  for (const int64_t d : settings.down_dims) {
    if (d < 1 || d % settings.n_groups != 0) {
      throw ConfigError(
          "ConditionalUnet1D: every down_dims entry must be a positive multiple of "
          "n_groups = " +
          std::to_string(settings.n_groups) + ", got " + std::to_string(d));
    }
  }
  const int64_t dsed = settings.diffusion_step_embed_dim;
  if (dsed < 4 || dsed % 2 != 0) {
    throw ConfigError("ConditionalUnet1D: step_embed_dim must be even and >= 4, got " +
                      std::to_string(dsed));
  }
}

// A residual block of the U-Net, in -> out channels, conditioned on cond_dim values.
ConditionalResidualBlock1D unet_res_block(int64_t in, int64_t out, int64_t cond_dim,
                                          const UnetSettings& settings) {
  return ConditionalResidualBlock1D(in, out, cond_dim, settings.kernel_size, settings.n_groups,
                                    settings.cond_predict_scale, settings.conv_impl);
}

// A ModuleList of `modules`, named "0", "1", ... in their order.
nn::ModuleList unet_module_list(std::initializer_list<std::shared_ptr<nn::Module>> modules) {
  nn::ModuleList list;
  for (const auto& module : modules) list->push_back(module);
  return list;
}

// The final block's GroupNorm groups: DP builds this block with Conv1dBlock's default
// n_groups = 8, not the configured value.
int64_t unet_final_groups(int64_t start_dim) {
  constexpr int64_t kFinalGroups = 8;
  if (start_dim % kFinalGroups != 0) {
    throw ConfigError(
        "ConditionalUnet1D: down_dims[0] must be a multiple of 8 (the final "
        "block's GroupNorm), got " +
        std::to_string(start_dim));
  }
  return kFinalGroups;
}

// Refuses a horizon that is not divisible by 2^(levels - 1).
void check_unet_horizon(int64_t horizon, size_t levels) {
  const int64_t factor = int64_t{1} << (levels - 1);
  HCP_CHECK(horizon % factor == 0, "ConditionalUnet1D: horizon "
                                       << horizon << " must be divisible by " << factor << " ("
                                       << levels << " levels)");
}

// The timesteps as [batch] of the sample's dtype, on its device.
torch::Tensor unet_timesteps(const torch::Tensor& timestep, const torch::Tensor& sample,
                             int64_t batch) {
  // 1. time: [B] or 0-d (or [1]) broadcast to [B], on the sample's device.
  torch::Tensor t = timestep.to(sample.device());
  if (t.dim() == 0) t = t.unsqueeze(0);
  HCP_CHECK(t.dim() == 1 && (t.size(0) == batch || t.size(0) == 1),
            "ConditionalUnet1D: timestep must be 0-d, [1] or [" << batch << "], got "
                                                                << timestep.sizes());
  return t.to(sample.scalar_type()).expand({batch});
}

// Refuses bf16 weights in a forward under autograd.
void check_unet_autograd(bool autograd, WeightPrecision weights) {
  if (autograd && weights != WeightPrecision::fp32) {
    throw ConfigError(
        "policy.unet.weights: bf16 is for inference only; training (a forward under autograd) "
        "needs fp32");
  }
}

// Runs the residual blocks of one forward call, in forward order, each on its FiLM embedding:
// its columns of the packed product of every block's Linear, or under autograd its own Linear.
class UnetFilmBlocks {
 public:
  UnetFilmBlocks(PackedLinear& packed, const torch::Tensor& mish_cond, bool autograd)
      : packed_(packed),
        mish_cond_(mish_cond),
        autograd_(autograd),
        film_(autograd ? torch::Tensor() : packed.forward(mish_cond)) {}  // [B, sum 2C]

  torch::Tensor run(ConditionalResidualBlock1D& block, const torch::Tensor& x) {
    const std::size_t i = next_block_++;
    if (autograd_) {
      torch::nn::Linear linear = block->cond_linear();
      return block->forward_embedded(x, linear->forward(mish_cond_));
    }
    const int64_t width =
        (i + 1 < packed_.size() ? packed_.offset(i + 1) : film_.size(1)) - packed_.offset(i);
    return block->forward_embedded(x, film_.narrow(1, packed_.offset(i), width));
  }

 private:
  const PackedLinear& packed_;
  const torch::Tensor& mish_cond_;
  const bool autograd_;
  const torch::Tensor film_;
  std::size_t next_block_ = 0;
};

}  // namespace

ConditionalUnet1DImpl::ConditionalUnet1DImpl(int64_t input_dim, int64_t global_cond_dim,
                                             const UnetSettings& settings)
    : input_dim_(input_dim), global_cond_dim_(global_cond_dim), settings_(settings) {
  check_unet_settings(input_dim, global_cond_dim, settings);
  const int64_t dsed = settings.diffusion_step_embed_dim;

  // Step encoder: SinusoidalPosEmb(d) -> Linear(d, 4d) -> Mish -> Linear(4d, d).
  step_embedding_ = SinusoidalPosEmb(dsed);
  step_in_ = nn::Linear(dsed, 4 * dsed);
  step_out_ = nn::Linear(4 * dsed, dsed);
  // Registered as DP's Sequential for the parameter names; forward calls the parts.
  register_module("diffusion_step_encoder",
                  nn::Sequential(step_embedding_, step_in_, nn::Mish(), step_out_));
  const int64_t cond_dim = dsed + global_cond_dim;

  // all_dims = [input_dim] + down_dims; levels are the consecutive (in, out) pairs.
  std::vector<int64_t> all_dims{input_dim};
  all_dims.insert(all_dims.end(), settings.down_dims.begin(), settings.down_dims.end());
  const size_t levels = settings.down_dims.size();
  // The residual blocks in the order forward() visits them, for the FiLM encoders.
  std::vector<ConditionalResidualBlock1D> blocks;
  auto res = [&](int64_t in, int64_t out) {
    blocks.push_back(unet_res_block(in, out, cond_dim, settings));
    return blocks.back();
  };

  nn::ModuleList down_modules;
  for (size_t i = 0; i < levels; ++i) {
    const int64_t din = all_dims[i], dout = all_dims[i + 1];
    DownLevel level{res(din, dout), res(dout, dout)};  // a braced list runs left to right
    nn::ModuleList entry = unet_module_list({level.res0.ptr(), level.res1.ptr()});
    if (i + 1 < levels) {
      level.downsample = Downsample1d(dout, settings.conv_impl);
      entry->push_back(level.downsample);
    }
    down_modules->push_back(entry);
    down_.push_back(level);
  }
  register_module("down_modules", down_modules);

  const int64_t mid_dim = all_dims.back();
  for (int i = 0; i < 2; ++i) mid_.push_back(res(mid_dim, mid_dim));
  register_module("mid_modules", unet_module_list({mid_[0].ptr(), mid_[1].ptr()}));

  // Over reversed(in_out[1:]); DP's `is_last` test never fires here, so every up level upsamples.
  nn::ModuleList up_modules;
  for (size_t i = levels - 1; i >= 1; --i) {
    const int64_t din = all_dims[i], dout = all_dims[i + 1];
    UpLevel level{res(2 * dout, din), res(din, din), Upsample1d(din)};
    up_modules->push_back(
        unet_module_list({level.res0.ptr(), level.res1.ptr(), level.upsample.ptr()}));
    up_.push_back(level);
  }
  register_module("up_modules", up_modules);

  // DP builds this block with Conv1dBlock's default n_groups = 8, not the configured value.
  const int64_t start_dim = settings.down_dims.front();
  final_block_ = Conv1dBlock(start_dim, start_dim, settings.kernel_size,
                             unet_final_groups(start_dim), settings.conv_impl);
  final_proj_ = nn::Conv1d(nn::Conv1dOptions(start_dim, input_dim, 1));
  register_module("final_conv", nn::Sequential(final_block_, final_proj_));

  // The FiLM encoders in the order forward() visits the blocks.
  for (const auto& block : blocks) film_.add(block->cond_linear());
  set_weight_precision(settings.weights);
}

void ConditionalUnet1DImpl::set_weight_precision(WeightPrecision weights) {
  if (weights != WeightPrecision::fp32 && settings_.conv_impl == ConvImpl::aten) {
    throw ConfigError(
        "policy.unet.weights: bf16 needs conv_impl auto or gemm (aten runs LibTorch's own "
        "kernels, on fp32 weights)");
  }
  if (weights != WeightPrecision::fp32 && !skinny_gemm_available()) {
    throw ConfigError(
        "policy.unet.weights: bf16 needs a CPU with AVX2 and FMA for its kernels, and this one has "
        "neither: use fp32");
  }
  settings_.weights = weights;
  for (DownLevel& level : down_) {
    level.res0->set_weights(weights);
    level.res1->set_weights(weights);
    if (level.downsample) level.downsample->set_weights(weights);
  }
  for (auto& block : mid_) block->set_weights(weights);
  for (UpLevel& level : up_) {
    level.res0->set_weights(weights);
    level.res1->set_weights(weights);
  }
  final_block_->set_weights(weights);
  film_.set_weights(weights);
}

torch::Tensor ConditionalUnet1DImpl::forward(const torch::Tensor& sample,
                                             const torch::Tensor& timestep,
                                             const torch::Tensor& global_cond) {
  HCP_CHECK(
      sample.dim() == 3 && sample.size(2) == input_dim_,
      "ConditionalUnet1D: sample must be [B, T, " << input_dim_ << "], got " << sample.sizes());
  const int64_t batch = sample.size(0);
  check_unet_horizon(sample.size(1), settings_.down_dims.size());

  // 1. The conditioning: the timesteps' step embedding, then global_cond.
  const torch::Tensor t = unet_timesteps(timestep, sample, batch);
  // The step encoder's parts in turn, so that its Mish is this conv_impl's (mish.h).
  torch::Tensor cond = step_out_->forward(models::mish(
      step_in_->forward(step_embedding_->forward(t)), settings_.conv_impl));  // [B, dsed]
  if (global_cond_dim_ > 0) {
    HCP_CHECK(global_cond.defined() && global_cond.dim() == 2 && global_cond.size(0) == batch &&
                  global_cond.size(1) == global_cond_dim_,
              "ConditionalUnet1D: global_cond must be ["
                  << batch << ", " << global_cond_dim_ << "], got "
                  << (global_cond.defined() ? global_cond.sizes() : torch::IntArrayRef{}));
    cond = torch::cat({cond, global_cond}, /*dim=*/-1);  // [B, dsed + global_cond_dim]
  } else {
    HCP_CHECK(!global_cond.defined() || global_cond.numel() == 0,
              "ConditionalUnet1D: built without global conditioning, got global_cond "
                  << global_cond.sizes());
  }

  // 2. The FiLM embeddings, cond_encoder = Linear(Mish(cond)) per block, with Mish once. Without
  // autograd every block's Linear runs as one packed product; under autograd each block keeps
  // its own Linear (the slices of one packed product cost a full-width zero-fill each in the
  // backward pass, measured slower at batch 64).
  const torch::Tensor mish_cond = models::mish(cond, settings_.conv_impl);
  const bool autograd = torch::GradMode::is_enabled() &&
                        (mish_cond.requires_grad() || final_proj_->weight.requires_grad());
  check_unet_autograd(autograd, settings_.weights);
  UnetFilmBlocks blocks(film_, mish_cond, autograd);

  // 3. U-Net over the horizon, channels first: [B, Da, T].
  torch::Tensor x = sample.transpose(1, 2);
  std::vector<torch::Tensor> skips;
  skips.reserve(down_.size());
  for (DownLevel& level : down_) {
    x = blocks.run(level.res0, x);
    x = blocks.run(level.res1, x);
    skips.push_back(x);
    if (level.downsample) x = level.downsample->forward(x);
  }
  for (ConditionalResidualBlock1D& block : mid_) x = blocks.run(block, x);
  for (UpLevel& level : up_) {
    x = torch::cat({x, skips.back()}, /*dim=*/1);
    skips.pop_back();
    x = blocks.run(level.res0, x);
    x = blocks.run(level.res1, x);
    x = level.upsample->forward(x);
  }
  x = final_block_->forward(x);
  x = conv1d(x, final_proj_->weight, final_proj_->bias, 1, 0, settings_.conv_impl);  // [B, Da, T]
  return x.transpose(1, 2);                                                          // [B, T, Da]
}

}  // namespace hcp::models
