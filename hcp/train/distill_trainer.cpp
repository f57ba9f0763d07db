#include "hcp/train/distill_trainer.h"

#include <spdlog/spdlog.h>
#include <torch/torch.h>

#include <algorithm>
#include <chrono>
#include <cmath>

#include "hcp/core/error.h"
#include "hcp/core/metrics_writer.h"
#include "hcp/core/progress.h"
#include "hcp/core/seeding.h"
#include "hcp/diffusion/ddim_scheduler.h"
#include "hcp/diffusion/ddpm_scheduler.h"
#include "hcp/diffusion/sigma_schedule.h"
#include "hcp/models/ema.h"
#include "hcp/policy/consistency_model.h"
#include "hcp/policy/diffusion_policy.h"
#include "hcp/policy/obs_preprocess.h"
#include "hcp/policy/sampler.h"
#include "hcp/train/checkpoint.h"
#include "hcp/train/policy_loader.h"
#include "hcp/train/training_data.h"

namespace fs = std::filesystem;

namespace hcp::train {
namespace {

// Grid indices of one batch, [B] int64 on the CPU, sigma_min <= s <= u <= t <= sigma_max (Eq. 6).
struct Triplet {
  torch::Tensor t, u, s;
};

// t from the configured distribution on 1..K-1; u = t - U{1..min(gap, t)}; s = u - U{1..min(gap,
// u)} (s = u = 0 at the bottom of the grid). All draws from `g`.
Triplet sample_triplet(const DistillSettings& d, std::int64_t K, std::int64_t centre,
                       std::int64_t B, at::Generator& g) {
  const auto i64 = torch::TensorOptions().dtype(torch::kInt64);
  Triplet out;
  out.t = torch::randint(1, K, {B}, g, i64);
  if (d.t_sampling == "window") {
    const std::int64_t lo = std::max<std::int64_t>(1, centre - d.window_half_width);
    const std::int64_t hi = std::min<std::int64_t>(K - 1, centre + d.window_half_width);
    const torch::Tensor in_window = torch::randint(lo, hi + 1, {B}, g, i64);
    const torch::Tensor pick = torch::rand({B}, g, torch::kFloat64) < d.window_share;
    out.t = torch::where(pick, in_window, out.t);
  }
  const auto back = [&](const torch::Tensor& from) {  // 1 + floor(U[0,1) * min(gap, from))
    const torch::Tensor span = torch::clamp_max(from, d.max_gap).to(torch::kFloat64);
    const torch::Tensor gap =
        1 + (torch::rand({B}, g, torch::kFloat64) * span).floor().to(torch::kInt64);
    return torch::where(from > 0, from - gap, from);
  };
  out.u = back(out.t);
  out.s = back(out.u);
  return out;
}

// The teacher's probability-flow ODE from grid index `from` to `to` (per sample, to <= from),
// one step of the configured solver; x_vp [B, T, Da] -> x_vp at `to`. Never an ancestral step
// (DESIGN §5). ddim: Song et al. Eq. 12 with eta = 0 (Euler in the VE variable); heun: Karras et
// al. Alg. 1's second-order step in sigma, dx_ve/dsigma = eps_hat.
torch::Tensor teacher_ode(policy::DiffusionModel& teacher, const diffusion::DdimScheduler& ddim,
                          const diffusion::SigmaSchedule& sigmas, const std::string& solver,
                          const torch::Tensor& x_vp, const torch::Tensor& from,
                          const torch::Tensor& to, const torch::Tensor& cond) {
  const c10::Device device = x_vp.device();
  const torch::Tensor eps = teacher->predict_eps(x_vp, from.to(device), cond);
  if (solver == "ddim") return ddim.ddim_step_between(eps, from, to, x_vp);
  const torch::Tensor x_ve = sigmas.to_ve(x_vp, from);
  const torch::Tensor dsigma = sigmas.sigma_at(to, x_vp) - sigmas.sigma_at(from, x_vp);
  const torch::Tensor euler = x_ve + dsigma * eps;
  const torch::Tensor eps_end = teacher->predict_eps(sigmas.to_vp(euler, to), to.to(device), cond);
  return sigmas.to_vp(x_ve + dsigma * 0.5 * (eps + eps_end), to);
}

// Per-sample mean squared error [B] of a, b [B, T, Da].
torch::Tensor per_sample_mse(const torch::Tensor& a, const torch::Tensor& b) {
  return (a - b).pow(2).flatten(1).mean(1);
}

std::string val_column(const char* prefix, std::int64_t t) {
  return std::string(prefix) + "_t" + std::to_string(t);
}

}  // namespace

DistillResult distill_student(const DistillInputs& in) {
  const DistillSettings& ds = in.distill;
  const TrainSettings& ts = ds.optim;
  const std::int64_t K = in.policy.noise_scheduler.num_train_timesteps;
  validate_distill_settings(ds, K);
  if (in.resume_from.empty() && in.teacher.empty()) {
    throw UsageError("distillation needs the teacher checkpoint (--teacher CKPT)");
  }

  // ---- data, schedules -------------------------------------------------------------------------
  const TrainingData training = load_training_data(in.dataset, in.policy, in.seed);
  const policy::PolicyShape& shape = training.shape;
  const data::SequenceSampler* val_windows = training.val ? training.val.get() : training.train.get();
  const diffusion::DdpmScheduler ddpm(in.policy.noise_scheduler);
  const diffusion::DdimScheduler ddim(in.policy.noise_scheduler);
  const diffusion::SigmaSchedule sigmas(ddpm);
  const std::string shape_json = policy::policy_shape_json(shape);

  std::int64_t centre = ds.switch_t;
  if (ds.t_sampling == "window" && centre < 0) {
    if (in.sampler.type != "hcp" && in.sampler.type != "hcp_chain") {
      throw ConfigError("distill.switch_t: -1 takes t_s from the sampler section, whose type is '" +
                        in.sampler.type + "'; set distill.switch_t or sampler.type: hcp");
    }
    const std::int64_t N = policy::resolved_inference_steps(in.sampler, in.policy.noise_scheduler);
    const policy::TeacherChain chain{nullptr, &ddpm, &ddim, N, false, 0.0};
    const std::int64_t prefix = in.sampler.prefix_steps.resolved("distill.switch_t -1 reads sampler");
    centre = chain.timestep_after(std::min(prefix, N));
    if (centre < 0) throw ConfigError("sampler.prefix_steps: the prefix covers the whole chain; no t_s");
  }

  // ---- teacher, student, target, EMA, optimizer ------------------------------------------------
  seed_torch(derive_seed(in.seed, "distill.init"));
  policy::DiffusionModel teacher(nullptr);
  policy::ConsistencyModel student(shape, in.policy);
  policy::ConsistencyModel ema(shape, in.policy);
  policy::ConsistencyModel target(nullptr);
  if (ds.target_decay > 0) target = policy::ConsistencyModel(shape, in.policy);

  data::Normalizer normalizer;
  std::int64_t start = 0;
  std::unique_ptr<Checkpoint> resumed;
  if (!in.resume_from.empty()) {
    resumed = std::make_unique<Checkpoint>(Checkpoint::open(in.resume_from));
    if (resumed->info().kind != "student") {
      throw Error(in.resume_from.string() + ": a " + resumed->info().kind +
                  " checkpoint cannot resume distillation (give a student checkpoint)");
    }
    if (resumed->info().shape_json != shape_json) {
      throw Error(in.resume_from.string() + ": the student was distilled on observations/actions " +
                  resumed->info().shape_json + " but this config and dataset give " + shape_json);
    }
    teacher = policy::DiffusionModel(shape, in.policy);
    resumed->load_module("teacher", *teacher);
    resumed->load_model(*student);
    normalizer = resumed->normalizer();
    start = resumed->info().step;
  } else {
    Checkpoint teacher_file = Checkpoint::open(in.teacher);
    teacher = load_teacher_model(teacher_file, shape, in.policy);
    student->init_from_teacher(teacher);  // phi <- the teacher's EMA weights (DESIGN §6)
    normalizer = teacher_file.normalizer();
  }
  teacher->eval();
  for (auto& p : teacher->parameters()) p.set_requires_grad(false);
  models::copy_module_state(*ema, *student);
  if (target) models::copy_module_state(*target, *student);
  if (resumed && ts.use_ema) resumed->load_ema(*ema);
  if (resumed && target) resumed->load_module("target", *target);
  teacher->to(in.device);
  student->to(in.device);
  ema->to(in.device);
  for (policy::ConsistencyModel* m : {&ema, &target}) {
    if (!*m) continue;
    (*m)->to(in.device);
    (*m)->eval();
    for (auto& p : (*m)->parameters()) p.set_requires_grad(false);
  }
  torch::optim::AdamW optimizer(
      student->parameters(), torch::optim::AdamWOptions(ts.lr)
                                 .betas({ts.betas[0], ts.betas[1]})
                                 .eps(ts.adam_eps)
                                 .weight_decay(ts.weight_decay));
  if (resumed) {
    resumed->load_optimizer(optimizer);
    spdlog::info("resuming distillation from {} at step {}", in.resume_from.string(), start);
    if (start >= ts.steps) {
      spdlog::warn("the checkpoint is at step {} >= distill.steps {}: nothing to do", start, ts.steps);
    }
  }
  resumed.reset();
  spdlog::info("distilling: K = {}, solver {}, t {} (centre {}), alpha {}, beta {}, target decay {}, "
               "CTM target {}, device {}",
               K, ds.solver, ds.t_sampling, centre, ds.alpha, ds.beta, ds.target_decay,
               ds.ctm_target, in.device.str());

  const RunDir run = in.open_run ? in.open_run() : in.run;
  MetricsWriter metrics(run.metrics());
  if (start > 0) metrics.restore("step", static_cast<double>(start));

  const auto save = [&](std::int64_t step) {
    const fs::path path = checkpoint_path(run, step);
    CheckpointContents contents;
    contents.model = student.ptr().get();
    contents.ema = ts.use_ema ? ema.ptr().get() : nullptr;
    contents.optimizer = &optimizer;
    contents.normalizer = &normalizer;
    contents.modules.push_back({"teacher", teacher.ptr().get()});
    if (target) contents.modules.push_back({"target", target.ptr().get()});
    save_checkpoint(path, contents, CheckpointInfo{"student", step, in.config_yaml, shape_json});
    prune_checkpoints(path.parent_path(), ts.keep_last);
    return path;
  };

  // Per-sample loss weight lambda(sigma) [B] (docs/method.md): 1, or sd^2 / (c_out^2 + sd^2).
  const auto weight = [&](const torch::Tensor& index, const torch::Tensor& like) {
    if (ds.weighting == "none") return torch::ones({like.size(0)}, like.options());
    const torch::Tensor c_out = sigmas.sigma_at(index, like).flatten() - sigmas.sigma_min();
    const double sd2 = ds.sigma_data * ds.sigma_data;
    return sd2 / (c_out * c_out + sd2);
  };

  // ---- validation: the one-jump x0 error against the ground truth -------------------------------
  const std::vector<std::int64_t> val_times = resolved_val_times(ds, K);
  const auto validate = [&](bool with_teacher) {
    torch::NoGradGuard no_grad;
    policy::ConsistencyModel& sampler_model = ts.use_ema ? ema : student;
    const bool was_training = sampler_model->is_training();
    sampler_model->eval();
    std::vector<double> student_mse(val_times.size(), 0.0), teacher_mse(val_times.size(), 0.0);
    for (std::int64_t b = 0; b < ts.val_batches; ++b) {
      at::Generator g = step_generator(in.seed, "distill.val", b);  // the same batches every time
      const auto batch = draw_batch(*val_windows, ts.batch_size, g);
      const policy::ObsBatch obs = policy::prepare_obs(
          policy::to_policy_obs(batch.obs, shape), shape, in.policy, normalizer, in.device);
      const torch::Tensor x0 = normalizer.normalize(data::Normalizer::kActionKey, batch.action.to(in.device));
      const torch::Tensor cond = sampler_model->encode(obs);
      const torch::Tensor teacher_cond = with_teacher ? teacher->encode(obs) : torch::Tensor();
      const torch::Tensor noise = policy::cpu_randn(x0.sizes(), g, in.device);
      for (size_t j = 0; j < val_times.size(); ++j) {
        const torch::Tensor index = torch::full({x0.size(0)}, val_times[j], torch::kInt64);
        const torch::Tensor x_vp = ddpm.add_noise(x0, noise, index);
        const torch::Tensor jump = sampler_model->forward(sigmas.to_ve(x_vp, index), index, cond);
        student_mse[j] += torch::mse_loss(jump.clamp(-1.0, 1.0), x0).item<double>();
        if (with_teacher) {  // the teacher's own one-jump estimate (Eq. 5), for reference
          const torch::Tensor eps = teacher->predict_eps(x_vp, index.to(in.device), teacher_cond);
          teacher_mse[j] +=
              torch::mse_loss(ddpm.predict_x0(eps, val_times[j], x_vp).clamp(-1.0, 1.0), x0).item<double>();
        }
      }
    }
    if (was_training) sampler_model->train();
    std::vector<Metric> row;
    for (size_t j = 0; j < val_times.size(); ++j) {
      student_mse[j] /= static_cast<double>(ts.val_batches);
      row.push_back({val_column("val_x0_mse", val_times[j]), student_mse[j]});
    }
    for (size_t j = 0; with_teacher && j < val_times.size(); ++j) {
      row.push_back({val_column("teacher_x0_mse", val_times[j]),
                     teacher_mse[j] / static_cast<double>(ts.val_batches)});
    }
    return std::make_pair(student_mse, row);
  };

  DistillResult result;
  result.start_step = start;
  result.val_times = val_times;
  if (start == 0) {
    auto [mse, row] = validate(true);
    result.initial_val_x0_mse = mse;
    row.insert(row.begin(), {"step", 0.0});
    metrics.append(row);
  }

  // ---- the loop ----------------------------------------------------------------------------------
  fs::path last_good = start > 0 ? in.resume_from : fs::path();
  student->train();
  ProgressReporter progress("distill", ts.steps - start);
  double interval[3] = {0.0, 0.0, 0.0};  // total, ctm, dsm
  std::int64_t interval_steps = 0;
  auto last_row_time = std::chrono::steady_clock::now();
  for (std::int64_t step = start; step < ts.steps; ++step) {
    const double lr = ts.lr * lr_factor(ts, step);
    for (auto& group : optimizer.param_groups()) {
      static_cast<torch::optim::AdamWOptions&>(group.options()).lr(lr);
    }
    at::Generator g = step_generator(in.seed, "distill.step", step);
    const auto batch = draw_batch(*training.train, ts.batch_size, g);
    const policy::ObsBatch obs = policy::prepare_obs(policy::to_policy_obs(batch.obs, shape), shape,
                                                     in.policy, normalizer, in.device);
    const torch::Tensor x0 = normalizer.normalize(data::Normalizer::kActionKey, batch.action.to(in.device));
    const std::int64_t B = x0.size(0);
    const Triplet idx = sample_triplet(ds, K, centre, B, g);
    const torch::Tensor noise = policy::cpu_randn(x0.sizes(), g, in.device);
    const torch::Tensor x_t = ddpm.add_noise(x0, noise, idx.t);  // q(x_t | x0)
    torch::Tensor x_u, x_s;
    {
      torch::NoGradGuard no_grad;  // the frozen teacher's ODE: x_t -> x_u -> x_s
      const torch::Tensor teacher_cond = teacher->encode(obs);
      x_u = teacher_ode(teacher, ddim, sigmas, ds.solver, x_t, idx.t, idx.u, teacher_cond);
      x_s = teacher_ode(teacher, ddim, sigmas, ds.solver, x_u, idx.u, idx.s, teacher_cond);
    }
    const torch::Tensor cond = student->encode(obs);
    // f(x, tau) = g_phi(x_ve, sigma(tau), c) (Eq. 7).
    const auto f = [&](policy::ConsistencyModel& m, const torch::Tensor& x_vp,
                       const torch::Tensor& index, const torch::Tensor& c) {
      return m->forward(sigmas.to_ve(x_vp, index), index, c);
    };
    // L_CTM (Eq. 8): the online branch against the stop-gradient target branch.
    const bool target_at_u = ds.ctm_target != "s";
    const torch::Tensor& online_x = target_at_u ? x_s : x_u;
    const torch::Tensor& online_i = target_at_u ? idx.s : idx.u;
    const torch::Tensor& target_x = target_at_u ? x_u : x_s;
    const torch::Tensor& target_i = target_at_u ? idx.u : idx.s;
    torch::Tensor loss_ctm = torch::zeros({}, x0.options());
    if (ds.alpha > 0) {
      const torch::Tensor online = f(student, online_x, online_i, cond);
      torch::Tensor reference;
      if (ds.ctm_target == "none") {
        reference = f(student, target_x, target_i, cond);
      } else {
        torch::NoGradGuard no_grad;
        reference = target ? f(target, target_x, target_i, target->encode(obs))
                           : f(student, target_x, target_i, cond.detach());
      }
      loss_ctm = (weight(online_i, x0) * per_sample_mse(online, reference)).mean();
    }
    // L_DSM (Eq. 9): the one-jump estimate from x_t against the ground-truth clean actions.
    torch::Tensor loss_dsm = torch::zeros({}, x0.options());
    if (ds.beta > 0) {
      loss_dsm = (weight(idx.t, x0) * per_sample_mse(f(student, x_t, idx.t, cond), x0)).mean();
    }
    const torch::Tensor loss = ds.alpha * loss_ctm + ds.beta * loss_dsm;  // Eq. 10
    const double loss_value = loss.item<double>();
    if (!std::isfinite(loss_value)) {
      progress.finish();
      throw_diverged("distillation", step + 1, loss_value, "distill.lr", last_good);
    }
    optimizer_update(optimizer, loss, student->parameters(), ts.grad_clip);
    if (ts.use_ema) models::ema_update(*ema, *student, models::ema_decay(ts.ema, step));
    if (target) models::ema_update(*target, *student, ds.target_decay);

    interval[0] += loss_value;
    interval[1] += loss_ctm.item<double>();
    interval[2] += loss_dsm.item<double>();
    ++interval_steps;
    const std::int64_t done = step + 1;
    const bool last = done == ts.steps;
    std::vector<Metric> row;
    if (done % ts.log_every == 0 || last) {
      const auto now = std::chrono::steady_clock::now();
      const double seconds = std::chrono::duration<double>(now - last_row_time).count();
      last_row_time = now;
      const double n = static_cast<double>(interval_steps);
      result.last_loss = interval[0] / n;
      row = {{"step", static_cast<double>(done)},
             {"loss", result.last_loss},
             {"loss_ctm", interval[1] / n},
             {"loss_dsm", interval[2] / n},
             {"lr", lr},
             {"steps_per_s", seconds > 0 ? n / seconds : 0.0}};
      std::fill(std::begin(interval), std::end(interval), 0.0);
      interval_steps = 0;
    }
    if (done % ts.val_every == 0 || last) {
      auto [mse, val_row] = validate(false);
      result.final_val_x0_mse = mse;
      if (row.empty()) row = {{"step", static_cast<double>(done)}};
      row.insert(row.end(), val_row.begin(), val_row.end());
      spdlog::info("step {}: one-jump x0 MSE at t = {}: {}", done, val_times.back(), mse.back());
    }
    if (!row.empty()) metrics.append(row);
    progress.update(done - start, {{"loss", loss_value}, {"lr", lr}});
    if (done % ts.checkpoint_every == 0 || last) {
      last_good = save(done);
      result.checkpoint = last_good;
    }
  }
  progress.finish();
  result.steps = std::max(start, ts.steps);
  if (!result.checkpoint.empty()) publish_checkpoint(result.checkpoint, run.path / "student.ckpt");
  return result;
}

}  // namespace hcp::train
