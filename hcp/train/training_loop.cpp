#include "hcp/train/training_loop.h"

#include <chrono>
#include <cmath>

#include "hcp/core/progress.h"
#include "hcp/train/training_data.h"

namespace hcp::train {

TrainingLoopResult run_training_loop(const TrainSettings& ts, const TrainingLoopSpec& spec,
                                     torch::optim::Optimizer& optimizer,
                                     const std::vector<torch::Tensor>& parameters,
                                     MetricsWriter& metrics, const TrainingLoopHooks& hooks) {
  TrainingLoopResult result;
  std::filesystem::path last_good = spec.last_good;
  ProgressReporter progress(spec.name, ts.steps - spec.start);
  double interval_loss = 0.0;
  std::vector<double> interval_parts;
  std::vector<std::string> part_names;
  std::int64_t interval_steps = 0;
  auto last_row_time = std::chrono::steady_clock::now();
  for (std::int64_t step = spec.start; step < ts.steps; ++step) {
    const double lr = ts.lr * lr_factor(ts, step);
    for (auto& group : optimizer.param_groups()) group.options().set_lr(lr);
    at::Generator g = step_generator(spec.seed, spec.name + ".step", step);
    const StepLoss loss = hooks.loss(step, g);
    const double loss_value = loss.loss.item<double>();
    if (!std::isfinite(loss_value)) {
      progress.finish();
      throw_diverged(spec.what, step + 1, loss_value, spec.lr_key, last_good);
    }
    optimizer_update(optimizer, loss.loss, parameters, ts.grad_clip);
    if (hooks.after_update) hooks.after_update(step);

    interval_loss += loss_value;
    if (interval_parts.empty()) {
      interval_parts.assign(loss.parts.size(), 0.0);
      for (const auto& [name, value] : loss.parts) part_names.push_back(name);
    }
    for (size_t i = 0; i < loss.parts.size(); ++i) interval_parts[i] += loss.parts[i].second.item<double>();
    ++interval_steps;
    const std::int64_t done = step + 1;
    const bool last = done == ts.steps;
    std::vector<Metric> row;
    if (done % ts.log_every == 0 || last) {
      const auto now = std::chrono::steady_clock::now();
      const double seconds = std::chrono::duration<double>(now - last_row_time).count();
      last_row_time = now;
      const double n = static_cast<double>(interval_steps);
      result.last_loss = interval_loss / n;
      row = {{"step", static_cast<double>(done)}, {"loss", result.last_loss}};
      for (size_t i = 0; i < part_names.size(); ++i) row.push_back({part_names[i], interval_parts[i] / n});
      row.push_back({"lr", lr});
      row.push_back({"steps_per_s", seconds > 0 ? n / seconds : 0.0});
      interval_loss = 0.0;
      std::fill(interval_parts.begin(), interval_parts.end(), 0.0);
      interval_steps = 0;
    }
    if (hooks.validate && (done % ts.val_every == 0 || last)) {
      const std::vector<Metric> val = hooks.validate(done);
      if (row.empty()) row = {{"step", static_cast<double>(done)}};
      row.insert(row.end(), val.begin(), val.end());
    }
    if (!row.empty()) metrics.append(row);
    progress.update(done - spec.start, {{"loss", loss_value}, {"lr", lr}});
    if (done % ts.checkpoint_every == 0 || last) {
      last_good = hooks.save(done);
      result.checkpoint = last_good;
    }
  }
  progress.finish();
  return result;
}

}  // namespace hcp::train
