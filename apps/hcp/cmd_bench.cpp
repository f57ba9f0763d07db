// hcp bench FILE.yaml [--teacher CKPT] [--student CKPT] [key=value ...]: NFE and latency of every
// sampler in bench.samplers (docs/benchmarks.md). Without checkpoints the networks are untrained
// (built from the policy section, which then needs shape_meta or a dataset): timing only.
#include <spdlog/spdlog.h>

#include <fstream>
#include <iostream>

#include "command.h"
#include "hcp/bench/layer_bench.h"
#include "hcp/bench/network_bench.h"
#include "hcp/bench/sampler_bench.h"
#include "hcp/core/atomic_file.h"
#include "hcp/core/error.h"
#include "hcp/core/logging.h"
#include "hcp/core/runtime.h"
#include "hcp/core/seeding.h"
#include "hcp/core/system_info.h"
#include "hcp/experiment/training_inputs.h"
#include "hcp/exporting/policy_export.h"
#include "hcp/exporting/scripted_policy.h"
#include "hcp/models/cpu_isa.h"
#include "hcp/models/parameter_count.h"
#include "hcp/policy/obs_preprocess.h"
#include "hcp/policy/policy_loader.h"

namespace fs = std::filesystem;

namespace hcp::cli {
namespace {

// Untrained networks from the policy section (timing only): the student is initialised from
// the teacher, as distillation starts.
policy::LoadedModels untrained_models(const experiment::ExperimentSettings& s,
                                      const Runtime& runtime) {
  const policy::PolicyShape shape = experiment::experiment_policy_shape(s);
  seed_torch(derive_seed(runtime.seed, "bench.init"));
  policy::LoadedModels out;
  out.models.policy = s.policy;
  out.models.device = runtime.device;
  out.models.teacher = policy::DiffusionModel(shape, s.policy);
  out.normalizer = policy::identity_normalizer(shape);
  return out;
}

// The networks to time: the checkpoints' (or untrained ones), with an untrained student from
// the teacher where there is none (timing only).
policy::LoadedModels bench_models(const ExperimentCommandArgs& args,
                                  const experiment::ExperimentSettings& s, const Runtime& runtime) {
  policy::LoadedModels loaded =
      args.teacher.empty() && args.student.empty()
          ? untrained_models(s, runtime)
          : policy::load_models({args.teacher, args.student}, runtime.device, &s.policy);
  if (!loaded.models.student) {
    loaded.models.student =
        policy::ConsistencyModel(loaded.models.teacher->shape(), loaded.models.policy);
    loaded.models.student->init_from_teacher(loaded.models.teacher);
    loaded.models.student->to(runtime.device);
  }
  return loaded;
}

std::string weights_label(const ExperimentCommandArgs& args) {
  if (!args.student.empty()) return "student " + args.student;
  return args.teacher.empty() ? "untrained" : "teacher " + args.teacher + ", untrained student";
}

// Each sampler also as its exported TorchScript modules (hcp export), on the same device: the
// hcp_ops archive ("torchscript") and the aten-only one ("torchscript-aten").
bench::BenchExporter torchscript_exporter(const c10::Device& device) {
  return [device](const policy::HybridPolicy& eager) {
    std::vector<bench::BenchExport> out;
    for (const auto kind : {exporting::ArchiveKernels::hcp_ops, exporting::ArchiveKernels::aten}) {
      const exporting::ExportedPolicy e = exporting::export_policy(eager, {}, kind);
      out.push_back(
          {kind == exporting::ArchiveKernels::aten ? "torchscript-aten" : "torchscript",
           std::make_unique<exporting::ScriptedPolicy>(e.module, e.metadata_json, device)});
    }
    return out;
  };
}

struct NetworkResults {
  std::vector<bench::NetworkRow> networks;
  std::vector<bench::LayerRow> layers;
  std::vector<std::pair<std::string, std::string>> sections;  ///< bench.json's extra sections
};

// bench.networks: whole networks per conv_impl, or (bench.layers) each convolution alone.
NetworkResults run_network_benches(const std::vector<bench::NetworkEntry>& networks,
                                   const experiment::ExperimentSettings& s,
                                   const models::ConditionalUnet1DImpl& unet,
                                   const bench::MachineRates& rates, std::uint64_t seed) {
  NetworkResults r;
  if (networks.empty()) return r;
  if (s.bench.layers) {
    spdlog::info("bench: the convolutions of {} networks, aten, gemm and auto (cpu_isa {})",
                 networks.size(), models::cpu_isa_name(models::cpu_isa()));
    r.layers = bench::run_layer_bench(networks, s.bench, unet.input_dim(), seed);
    r.sections.emplace_back("layers", bench::layer_json_rows(r.layers));
  } else {
    spdlog::info("bench: {} networks x {} conv_impls", networks.size(), s.bench.conv_impls.size());
    r.networks = bench::run_network_bench(networks, s.bench, unet.input_dim(),
                                          unet.global_cond_dim(), rates, seed);
    r.sections.emplace_back("networks", bench::network_json_rows(r.networks));
  }
  return r;
}

}  // namespace

void add_bench_command(CLI::App& root, Commands& commands) {
  const ExperimentCommand command = add_experiment_command(
      root, "bench",
      "Time every sampler of bench.samplers: NFE, median and p90 latency, ratio to DDPM",
      {"a teacher checkpoint (default: untrained weights)",
       "a student checkpoint (holds its teacher)"});
  commands.push_back(command.runs([](ExperimentCommandArgs& args) {
    const experiment::Experiment experiment = load_experiment_args(args.experiment);
    const experiment::ExperimentSettings& s = experiment.settings;
    const std::vector<bench::BenchEntry> entries =
        bench::resolve_bench_entries(s.bench, experiment.config.source());
    const std::vector<bench::NetworkEntry> networks =
        bench::resolve_network_entries(s.bench, experiment.config.source());
    if (entries.empty() && networks.empty()) {
      throw ConfigError(
          "bench: nothing to time (bench.samplers and bench.networks are both empty)");
    }
    const Runtime runtime = apply_runtime(s.runtime);

    policy::LoadedModels loaded = bench_models(args, s, runtime);
    const std::string weights = weights_label(args);
    spdlog::info(
        "bench '{}': {} samplers, batch sizes {}, {} calls after {} warm-up, device {}, "
        "{} threads, weights: {}",
        s.name, entries.size(), s.bench.batch_sizes.size(), s.bench.calls, s.bench.warmup,
        runtime.device.str(), runtime.threads, weights);
    const bench::BenchExporter exporter = torchscript_exporter(runtime.device);
    auto rows = bench::run_bench(loaded.models, loaded.normalizer, entries, s.bench, runtime.seed,
                                 exporter);
    // Floors and the network bench use this machine's CPU rates, measured now: a sampler row on
    // a GPU has no floor here ("-").
    const bench::MachineRates rates = bench::measure_machine_rates();
    const models::ConditionalUnet1D& unet = loaded.models.teacher->unet;
    const std::int64_t params = models::count_parameters(*unet);
    for (auto& row : rows) {
      if (!runtime.device.is_cpu()) break;
      row.floor_ms_per_nfe =
          bench::unet_floor_ms(unet->settings(), params, unet->input_dim(), unet->global_cond_dim(),
                               s.policy.horizon, row.batch, rates);
    }
    const NetworkResults net = run_network_benches(networks, s, *unet, rates, runtime.seed);
    const RunDir run = create_run_dir(s.run, s.name);
    write_file_atomic(run.config(), experiment.resolved_yaml());
    const SystemInfo info = system_info();
    write_file_atomic(
        run.path / "bench.json",
        bench::bench_json(rows,
                          {{"experiment", s.name},
                           {"device", runtime.device.str()},
                           {"cpu", info.cpu},
                           {"cpu_isa", models::cpu_isa_name(models::cpu_isa())},
                           {"threads", std::to_string(runtime.threads)},
                           {"blas", info.blas},
                           {"torch", info.torch_version},
                           {"weights", weights},
                           {"calls", std::to_string(s.bench.calls)},
                           {"warmup", std::to_string(s.bench.warmup)},
                           {"read_gb_s", detail::format_double(rates.read_gb_s)},
                           {"sgemm_gflop_s", detail::format_double(rates.sgemm_gflop_s)}},
                          net.sections));
    if (!rows.empty()) std::cout << bench::bench_table(rows);
    if (!net.networks.empty()) std::cout << bench::network_table(net.networks, rates);
    if (!net.layers.empty()) std::cout << bench::layer_table(net.layers);
    return finish_run(run);
  }));
}

}  // namespace hcp::cli
