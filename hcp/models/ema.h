// Exponential moving average of a model's weights, as DP's EMAModel.step
// (`diffusion_policy/model/diffusion/ema_model.py`; docs/teacher.md). The decay schedule is
// ema_decay() in ema_settings.h. Torch-free header.
#pragma once

#include <memory>

#include "hcp/models/ema_settings.h"

namespace torch::nn {
class Module;
}  // namespace torch::nn

namespace hcp {
class WorkerPool;
}  // namespace hcp

namespace hcp::models {

/// One EMA step, under NoGradGuard. Parameters are matched by name (`named_parameters()`):
///   requires_grad on the model's parameter: ema_p = decay * ema_p + (1 - decay) * p
///   otherwise (frozen):                    ema_p = p
/// Buffers are copied (DP copies BatchNorm statistics; our models have none, but any buffer of the
/// model is the model's current state, not something to average). Values are converted to the
/// EMA tensor's dtype and device. Throws hcp::Error naming the parameter or buffer when the two
/// modules do not have the same names and shapes.
/// With a `pool` of several threads the tensors are updated side by side (the same bits: each
/// update touches only its own pair of tensors).
void ema_update(torch::nn::Module& ema, const torch::nn::Module& model, double decay,
                WorkerPool* pool = nullptr);

/// Copies every parameter and buffer of `source` into `target` by name (the C++ stand-in for DP's
/// `copy.deepcopy(model)`: build a second model with the same settings, then copy). Same checks
/// and errors as ema_update().
void copy_module_state(torch::nn::Module& target, const torch::nn::Module& source);

/// Two modules' tensors matched by name once, with the checks of ema_update(), for the updates of
/// every training step without rebuilding four name tables each time: the EMA, the target
/// network, the gradient shards' replicas. Both modules must outlive it and keep their tensors
/// (build it after any checkpoint is loaded).
class ModulePairs {
 public:
  ModulePairs(torch::nn::Module& target, const torch::nn::Module& source);
  ~ModulePairs();
  ModulePairs(ModulePairs&&) noexcept;
  ModulePairs& operator=(ModulePairs&&) noexcept;

  /// ema_update(target, source, decay, pool): the same bits.
  void ema_update(double decay, WorkerPool* pool = nullptr) const;
  /// copy_module_state(target, source): the same bits.
  void copy(WorkerPool* pool = nullptr) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace hcp::models
