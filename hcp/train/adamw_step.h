// One step of torch::optim::AdamW on several threads (docs/teacher.md, "Training on every
// core"). LibTorch 1.13's algorithm, op for op: decoupled weight decay p *= 1 - lr wd, then
//   m = beta1 m + (1 - beta1) g,  v = beta2 v + (1 - beta2) g^2,
//   p -= lr / (1 - beta1^t) * m / (sqrt(v) / sqrt(1 - beta2^t) + eps).
// Each parameter's update reads and writes only its own tensors, so the parameters can be cut
// into ranges updated side by side, and any cut gives the bits of optimizer.step(). The state
// stays the optimizer's own (its checkpoints load and save as before).
#pragma once

#include "hcp/core/worker_pool.h"

namespace torch::optim {
class AdamW;
}  // namespace torch::optim

namespace hcp::train {

/// optimizer.step(), with the parameters' updates spread over `pool`'s threads (nullptr or one
/// thread: in turn on the calling thread). New parameters get their state first, in order.
void adamw_step(torch::optim::AdamW& optimizer, WorkerPool* pool);

}  // namespace hcp::train
