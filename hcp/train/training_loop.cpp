#include "hcp/train/training_loop.h"

#include <chrono>
#include <cmath>
#include <optional>
#include <ostream>

#include "hcp/core/progress.h"
#include "hcp/core/seeding.h"
#include "hcp/models/crop_randomizer.h"
#include "hcp/policy/policy.h"
#include "hcp/train/training_data.h"

namespace hcp::train {
namespace {

// A step's loss values [loss, parts...] (the mean over the shards) after the backward pass of
// every shard; the gradients are in `parameters` (the shards' mean). part_names is filled by the
// first step.
std::vector<torch::Tensor> shard_losses(const TrainingLoopSpec& spec,
                                        const TrainingLoopHooks& hooks, std::int64_t step,
                                        at::Generator& g,
                                        const std::vector<torch::Tensor>& parameters,
                                        std::vector<std::string>& part_names) {
  const auto values_of = [](const StepLoss& loss) {
    std::vector<torch::Tensor> values{loss.loss.detach().reshape({})};
    for (const auto& part : loss.parts) {
      values.push_back(part.second.detach().to(loss.loss.dtype()).reshape({}));
    }
    return values;
  };
  const auto name_parts = [&](const StepLoss& loss) {
    if (!part_names.empty()) return;
    for (const auto& [name, value] : loss.parts) part_names.push_back(name);
  };
  const int n = spec.shards ? spec.shards->count() : 1;
  if (n == 1) {
    const StepLoss loss = hooks.loss(step, g, 0);
    name_parts(loss);
    loss.loss.backward();
    return values_of(loss);
  }
  // Every shard draws from its own copy of the step's generator, made before any of them draws;
  // random crops inside the networks draw from a generator of their own per shard.
  std::vector<at::Generator> generators;
  for (int s = 0; s < n; ++s) generators.push_back(g.clone());
  std::vector<StepLoss> losses(static_cast<size_t>(n));
  std::vector<std::vector<torch::Tensor>> shard_params(static_cast<size_t>(n));
  shard_params[0] = parameters;
  spec.shards->run([&](int s) {
    if (s > 0) {
      hooks.sync_shard(s);
      shard_params[static_cast<size_t>(s)] = hooks.shard_parameters(s);
    }
    models::ScopedCropGenerator crops(policy::make_generator(derive_seed(
        spec.seed, spec.name + ".crop." + std::to_string(step) + "." + std::to_string(s))));
    StepLoss& loss = losses[static_cast<size_t>(s)];
    loss = hooks.loss(step, generators[static_cast<size_t>(s)], s);
    loss.loss.backward();
  });
  GradientShards::reduce(shard_params, spec.shards->pool());
  name_parts(losses[0]);
  std::vector<torch::Tensor> mean = values_of(losses[0]);
  for (int s = 1; s < n; ++s) {
    const std::vector<torch::Tensor> v = values_of(losses[static_cast<size_t>(s)]);
    for (size_t j = 0; j < mean.size(); ++j) mean[j] = mean[j] + v[j];
  }
  for (auto& m : mean) m = m / static_cast<double>(n);
  return mean;
}

// The step losses not yet moved to the host, and the sums of the metrics interval they count in.
struct LoopStepLosses {
  LoopStepLosses(const TrainingLoopSpec& spec, ProgressReporter& progress,
                 const std::filesystem::path& last_good)
      : spec(spec), progress(progress), last_good(last_good), pending_first(spec.start) {}

  // Moves the pending losses to the host and adds them to the interval; a non-finite one ends
  // the progress line and throws the divergence error (naming the last good checkpoint).
  void drain() {
    if (pending.empty()) return;
    const torch::Tensor values =
        torch::stack(pending).to(torch::kCPU, torch::kFloat64);  // [n, 1 + parts]
    const auto acc = values.accessor<double, 2>();
    for (std::int64_t i = 0; i < acc.size(0); ++i) {
      if (!std::isfinite(acc[i][0])) {
        progress.finish();
        throw_diverged(spec.what, pending_first + i + 1, acc[i][0], spec.lr_key, last_good);
      }
      interval_loss += acc[i][0];
      for (std::int64_t j = 1; j < acc.size(1); ++j) interval_parts[j - 1] += acc[i][j];
      shown_loss = acc[i][0];
    }
    pending.clear();
  }

  // The metrics row of the interval that ends after `done` steps (its mean loss in `mean_loss`
  // and the row, with the parts, the learning rate and the steps per second); the sums restart.
  std::vector<Metric> interval_row(std::int64_t done, double lr, double& mean_loss) {
    const auto now = std::chrono::steady_clock::now();
    const double seconds = std::chrono::duration<double>(now - last_row_time).count();
    last_row_time = now;
    const double n = static_cast<double>(interval_steps);
    mean_loss = interval_loss / n;
    std::vector<Metric> row = {{"step", static_cast<double>(done)}, {"loss", mean_loss}};
    for (size_t i = 0; i < part_names.size(); ++i)
      row.push_back({part_names[i], interval_parts[i] / n});
    row.push_back({"lr", lr});
    row.push_back({"steps_per_s", seconds > 0 ? n / seconds : 0.0});
    interval_loss = 0.0;
    std::fill(interval_parts.begin(), interval_parts.end(), 0.0);
    interval_steps = 0;
    return row;
  }

  const TrainingLoopSpec& spec;
  ProgressReporter& progress;
  const std::filesystem::path& last_good;
  std::vector<torch::Tensor> pending;  // [1 + parts] per step, detached
  std::vector<std::string> part_names;
  double interval_loss = 0.0;
  std::vector<double> interval_parts;
  std::int64_t interval_steps = 0;
  std::int64_t pending_first;  // the step of pending[0]
  double shown_loss = 0.0;
  std::chrono::steady_clock::time_point last_row_time = std::chrono::steady_clock::now();
};

// Step `step` up to its update and the hooks after it: the learning rate, the step's generator,
// the shards' losses and gradients (queued in `losses`), the update. Returns the learning rate.
double run_loop_step(const TrainSettings& ts, const TrainingLoopSpec& spec,
                     torch::optim::Optimizer& optimizer,
                     const std::vector<torch::Tensor>& parameters, const TrainingLoopHooks& hooks,
                     std::int64_t step, LoopStepLosses& losses) {
  const double lr = ts.lr * lr_factor(ts, step);
  for (auto& group : optimizer.param_groups()) group.options().set_lr(lr);
  at::Generator g = step_generator(spec.seed, spec.name + ".step", step);
  optimizer.zero_grad();
  const std::vector<torch::Tensor> values =
      shard_losses(spec, hooks, step, g, parameters, losses.part_names);
  if (losses.interval_parts.empty()) losses.interval_parts.assign(losses.part_names.size(), 0.0);
  if (losses.pending.empty()) losses.pending_first = step;
  torch::Tensor stacked = torch::stack(values);
  if (hooks.average) hooks.average({stacked});  // every rank logs and checks the global mean
  losses.pending.push_back(stacked);
  // A loss that is already non-finite is not applied (checked here only where it costs
  // nothing: on the CPU the value is ready).
  if (!stacked.is_cuda()) {
    const double now = stacked[0].item<double>();
    if (!std::isfinite(now)) losses.drain();
    losses.shown_loss = now;
  }
  optimizer_update(optimizer, parameters, ts.grad_clip, hooks.average,
                   spec.shards ? spec.shards->pool() : nullptr);
  if (hooks.after_update) hooks.after_update(step);
  if (hooks.check_in_sync) hooks.check_in_sync(step);
  return lr;
}

}  // namespace

TrainingLoopResult run_training_loop(const TrainSettings& ts, const TrainingLoopSpec& spec,
                                     torch::optim::Optimizer& optimizer,
                                     const std::vector<torch::Tensor>& parameters,
                                     MetricsWriter& metrics, const TrainingLoopHooks& hooks) {
  TrainingLoopResult result;
  std::filesystem::path last_good = spec.last_good;
  std::ostream silent(nullptr);  // a stream without a buffer writes nothing
  // Sharded steps: every thread, this one included, runs with the shards' intra-op threads.
  std::optional<ScopedIntraOpThreads> intra_op;
  if (spec.shards && spec.shards->workers() > 1) intra_op.emplace(spec.shards->intra_op_threads());
  ProgressReporter progress = spec.quiet
                                  ? ProgressReporter(spec.name, ts.steps - spec.start, silent)
                                  : ProgressReporter(spec.name, ts.steps - spec.start);
  // The step losses stay on the device until a metrics row, a checkpoint or the end needs them:
  // one host transfer per interval instead of one sync per step (on a GPU each .item() waits for
  // the whole step). A non-finite loss is still found at its exact step, and before any
  // checkpoint is written, so a diverged update never reaches a checkpoint.
  LoopStepLosses losses(spec, progress, last_good);
  for (std::int64_t step = spec.start; step < ts.steps; ++step) {
    const double lr = run_loop_step(ts, spec, optimizer, parameters, hooks, step, losses);

    ++losses.interval_steps;
    const std::int64_t done = step + 1;
    const bool last = done == ts.steps;
    const bool log_row = done % ts.log_every == 0 || last;
    const bool save = done % ts.checkpoint_every == 0 || last;
    const bool validate = hooks.validate && (done % ts.val_every == 0 || last);
    if (log_row || save || validate) losses.drain();
    std::vector<Metric> row;
    if (log_row) row = losses.interval_row(done, lr, result.last_loss);
    if (validate) {
      const std::vector<Metric> val = hooks.validate(done);
      if (row.empty()) row = {{"step", static_cast<double>(done)}};
      row.insert(row.end(), val.begin(), val.end());
    }
    if (!row.empty()) metrics.append(row);
    progress.update(done - spec.start, {{"loss", losses.shown_loss}, {"lr", lr}});
    if (save) {
      last_good = hooks.save(done);
      result.checkpoint = last_good;
    }
  }
  progress.finish();
  return result;
}

}  // namespace hcp::train
