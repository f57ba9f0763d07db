#include "hcp/train/teacher_trajectories.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>

#include "hcp/core/error.h"
#include "hcp/diffusion/ddim_scheduler.h"
#include "hcp/policy/obs_preprocess.h"

namespace hcp::train {

policy::SamplerPlan ode_twin(const policy::SamplerPlan& jumping,
                             const diffusion::NoiseScheduleSettings& schedule) {
  HCP_CHECK(jumping.jump_timestep >= 0, "a trajectory source must jump (its plan has no jump)");
  policy::SamplerPlan twin;
  twin.teacher_steps = jumping.teacher_steps;
  const auto ode = diffusion::DdimScheduler(schedule).ode_steps_to_zero(jumping.jump_timestep);
  twin.teacher_steps.insert(twin.teacher_steps.end(), ode.begin(), ode.end());
  twin.clamp_output = true;
  twin.relabelled_from = jumping.relabelled_from;
  return twin;
}

TrajectoryBatch run_trajectories(const policy::Sampler& twin, std::int64_t jump_time,
                                 const torch::Tensor& cond, std::int64_t batch,
                                 const policy::Sampler::NoiseSource& noise) {
  const std::size_t first_ode =
      twin.plan().teacher_steps.size() - static_cast<std::size_t>(jump_time + 1);
  std::vector<torch::Tensor> states(static_cast<std::size_t>(jump_time + 1));
  const auto observe = [&](std::size_t step, const torch::Tensor& x) {
    if (step < first_ode || step >= twin.plan().teacher_steps.size()) return;
    states[static_cast<std::size_t>(jump_time) - (step - first_ode)] = x;  // step first_ode: t_j
  };
  policy::SamplerConditioning c;
  c.teacher = cond;
  TrajectoryBatch out;
  out.endpoint = twin.run(c, batch, noise, observe);
  out.states = torch::stack(states, 1);
  return out;
}

torch::Tensor teacher_ode_endpoint(const policy::DiffusionModel& teacher,
                                   const policy::DiffusionPolicySettings& policy,
                                   const torch::Tensor& x_t, std::int64_t t,
                                   const torch::Tensor& cond) {
  policy::SamplerPlan jump;
  jump.jump_timestep = t;
  policy::SamplerModels models;
  models.teacher = teacher;
  models.policy = policy;
  models.device = x_t.device();
  const policy::Sampler twin(models, ode_twin(jump, policy.noise_scheduler));
  policy::SamplerConditioning c;
  c.teacher = cond;
  // Draw 0 is the start; DDIM with eta = 0 draws nothing it uses.
  return twin.run(c, x_t.size(0), [&](std::int64_t k) { return k == 0 ? x_t : torch::Tensor(); });
}

TeacherTrajectories::TeacherTrajectories(const TrajectoryCacheSpec& spec,
                                         const data::SequenceSampler& windows,
                                         const policy::PolicyShape& shape,
                                         const policy::DiffusionPolicySettings& policy,
                                         const data::Normalizer& normalizer,
                                         const policy::DiffusionModel& teacher,
                                         const std::vector<TrajectorySource>& sources) {
  HCP_CHECK(!sources.empty(), "teacher trajectories need at least one source plan that jumps");
  HCP_CHECK(spec.batch >= 1, "teacher trajectories: batch " << spec.batch << " must be >= 1");
  torch::NoGradGuard no_grad;
  const auto started = std::chrono::steady_clock::now();
  const std::int64_t per_source = std::max<std::int64_t>(
      1, (spec.trajectories + static_cast<std::int64_t>(sources.size()) - 1) /
             static_cast<std::int64_t>(sources.size()));
  std::int64_t longest = 0;
  for (const TrajectorySource& s : sources) {
    HCP_CHECK(s.plan.jump_timestep >= 1, s.label << ": a trajectory source must jump from t >= 1");
    longest = std::max(longest, s.plan.jump_timestep + 1);
    source_jumps_.push_back(s.plan.jump_times());
  }
  policy::SamplerModels models;
  models.teacher = teacher;
  models.policy = policy;
  models.device = spec.device;
  std::vector<torch::Tensor> states, endpoints;
  std::int64_t chunk = 0;
  double nfe = 0;
  for (size_t si = 0; si < sources.size(); ++si) {
    const TrajectorySource& source = sources[si];
    const std::int64_t t_j = source.plan.jump_timestep;
    const policy::Sampler twin(models, ode_twin(source.plan, policy.noise_scheduler));
    for (std::int64_t done = 0; done < per_source; done += spec.batch, ++chunk) {
      const std::int64_t b = std::min(spec.batch, per_source - done);
      at::Generator g = step_generator(spec.seed, "distill.trajectories", chunk);
      const torch::Tensor idx =
          torch::randint(static_cast<std::int64_t>(windows.size()), {b}, g, torch::kInt64)
              .contiguous();
      const std::vector<std::int64_t> picked(idx.data_ptr<std::int64_t>(),
                                             idx.data_ptr<std::int64_t>() + b);
      const data::SequenceBatch batch = windows.batch(picked);
      const policy::ObsBatch obs = policy::prepare_obs(policy::to_policy_obs(batch.obs, shape),
                                                       shape, policy, normalizer, spec.device);
      policy::DiffusionModel net = teacher;
      const torch::Tensor cond = net->encode(obs);
      TrajectoryBatch run = run_trajectories(twin, t_j, cond, b, twin.draws_from(g, b));
      if (run.states.size(1) < longest) {  // pad to L rows; rows above t_j are never read
        run.states = torch::cat({run.states, run.states.narrow(1, 0, 1).expand(
                                                 {b, longest - run.states.size(1),
                                                  run.states.size(2), run.states.size(3)})},
                                1);
      }
      states.push_back(run.states.to(torch::kCPU));
      endpoints.push_back(run.endpoint.to(torch::kCPU));
      windows_.insert(windows_.end(), picked.begin(), picked.end());
      source_of_.insert(source_of_.end(), static_cast<size_t>(b), static_cast<int>(si));
      top_.insert(top_.end(), static_cast<size_t>(b), t_j);
      nfe += static_cast<double>(b) * static_cast<double>(twin.plan().teacher_steps.size());
    }
  }
  states_ = torch::cat(states, 0).to(spec.device);
  endpoints_ = torch::cat(endpoints, 0).to(spec.device);
  seconds_ = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  nfe_per_trajectory_ = nfe / static_cast<double>(windows_.size());
  std::string labels;
  for (const TrajectorySource& s : sources) labels += (labels.empty() ? "" : ", ") + s.label;
  spdlog::info("teacher trajectories: {} ({} per source: {}), {:.0f} teacher NFE each, {:.1f} s",
               windows_.size(), per_source, labels, nfe_per_trajectory_, seconds_);
}

TrajectoryPairs TeacherTrajectories::draw(const DistillSettings& d, std::int64_t B,
                                          at::Generator& g, const BatchShard& shard) const {
  const auto kInt64 = torch::TensorOptions().dtype(torch::kInt64);
  // Every draw is made whatever the settings (as sample_time_pairs), then cut to the shard.
  const torch::Tensor which = torch::randint(size(), {B}, g, kInt64);
  const torch::Tensor jump_pick = torch::rand({B}, g, torch::kFloat64);
  const torch::Tensor offset = torch::randint(0, d.window_half_width + 1, {B}, g, kInt64);
  const torch::Tensor in_window = (torch::rand({B}, g, torch::kFloat64) < d.window_share) &
                                  (d.t_sampling == TimeSampling::windows);
  const torch::Tensor uniform = torch::rand({B}, g, torch::kFloat64);
  const torch::Tensor to_zero = torch::rand({B}, g, torch::kFloat64) < d.to_zero_share;
  const torch::Tensor gap_draw = torch::rand({B}, g, torch::kFloat64);

  const auto longs = [](const torch::Tensor& x) {
    const torch::Tensor c = x.to(torch::kInt64).contiguous();
    return std::vector<std::int64_t>(c.data_ptr<std::int64_t>(),
                                     c.data_ptr<std::int64_t>() + c.numel());
  };
  const auto doubles = [](const torch::Tensor& x) {
    const torch::Tensor c = x.to(torch::kFloat64).contiguous();
    return std::vector<double>(c.data_ptr<double>(), c.data_ptr<double>() + c.numel());
  };
  const std::vector<std::int64_t> which_v = longs(which), offset_v = longs(offset),
                                  window_v = longs(in_window), zero_v = longs(to_zero);
  const std::vector<double> pick_v = doubles(jump_pick), uniform_v = doubles(uniform),
                            gap_v = doubles(gap_draw);
  const std::int64_t begin = shard.end == 0 ? 0 : shard.begin;
  const std::int64_t end = shard.end == 0 ? B : shard.end;
  std::vector<std::int64_t> n(static_cast<size_t>(end - begin)), t(n.size()), u(n.size());
  for (std::int64_t i = begin; i < end; ++i) {
    const size_t at = static_cast<size_t>(i);
    const std::int64_t k = which_v[at];
    const std::int64_t top = top_[static_cast<size_t>(k)];
    const auto& jumps = source_jumps_[static_cast<size_t>(source_of_[static_cast<size_t>(k)])];
    std::int64_t ti = 0;
    if (window_v[at] != 0) {
      const auto j = std::min<std::size_t>(
          jumps.size() - 1,
          static_cast<std::size_t>(pick_v[at] * static_cast<double>(jumps.size())));
      ti = std::clamp<std::int64_t>(jumps[j] - offset_v[at], 1, top);
    } else {
      ti = 1 + std::min<std::int64_t>(
                   top - 1, static_cast<std::int64_t>(uniform_v[at] * static_cast<double>(top)));
    }
    const std::int64_t span = std::clamp<std::int64_t>(ti - 1, 0, d.max_gap);
    const std::int64_t gap = 1 + static_cast<std::int64_t>(gap_v[at] * static_cast<double>(span));
    const size_t r = static_cast<size_t>(i - begin);
    n[r] = k;
    t[r] = ti;
    u[r] = zero_v[at] != 0 ? 0 : std::max<std::int64_t>(ti - gap, 0);
  }
  TrajectoryPairs out;
  for (const std::int64_t k : n) out.windows.push_back(windows_[static_cast<size_t>(k)]);
  const torch::Tensor rows = torch::tensor(n, kInt64).to(states_.device());
  out.t = torch::tensor(t, kInt64);
  out.u = torch::tensor(u, kInt64);
  const torch::Tensor picked = states_.index_select(0, rows);  // [b, L, T, Da]
  const auto at_time = [&](const torch::Tensor& times) {
    const torch::Tensor index = times.to(states_.device())
                                    .view({-1, 1, 1, 1})
                                    .expand({picked.size(0), 1, picked.size(2), picked.size(3)});
    return picked.gather(1, index).squeeze(1);
  };
  out.x_t = at_time(out.t);
  out.x_u = at_time(out.u);
  out.endpoint = endpoints_.index_select(0, rows);
  return out;
}

}  // namespace hcp::train
