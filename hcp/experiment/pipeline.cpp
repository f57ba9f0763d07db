#include "hcp/experiment/pipeline.h"

#include <spdlog/spdlog.h>
#include <torch/torch.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <map>
#include <optional>

#include "hcp/core/atomic_file.h"
#include "hcp/core/digest.h"
#include "hcp/core/error.h"
#include "hcp/core/file_lock.h"
#include "hcp/core/logging.h"
#include "hcp/core/progress.h"
#include "hcp/core/runtime.h"
#include "hcp/core/system_info.h"
#include "hcp/core/text.h"
#include "hcp/distributed/process_group.h"
#include "hcp/experiment/collect_demos.h"
#include "hcp/experiment/report.h"
#include "hcp/experiment/run_digest.h"
#include "hcp/experiment/stage_cache.h"
#include "hcp/experiment/stage_key.h"
#include "hcp/experiment/switch_time.h"
#include "hcp/experiment/training_inputs.h"
#include "hcp/models/cpu_isa.h"
#include "hcp/policy/sampler.h"
#include "hcp/train/training_data.h"

namespace fs = std::filesystem;

namespace hcp::experiment {
namespace {

enum class Kind { dataset, teacher, switch_time, student, eval };

const char* kind_name(Kind k) {  // the stage folders' and --only's names, in Kind's order
  static constexpr const char* names[] = {"dataset", "teacher", "switch_time", "student", "eval"};
  return names[static_cast<int>(k)];
}

// The digest a stage's output is known by, which the stages downstream are keyed on. A file of
// data (demonstrations, eval.json) by its bytes; a trained checkpoint by what it was trained from
// (its key and its inputs' digests): two trainings of the same config give equal weights but not
// equal files (the archive's record folder is named after its temporary file, and some records
// differ between saves), so bytes would make every retraining look like a new model.
std::string output_digest(const fs::path& output, const std::string& key,
                          const std::map<std::string, std::string>& inputs) {
  if (output.extension() != ".ckpt") return digest_file(output);
  Digest digest;
  digest.add(key);
  for (const auto& [name, value] : inputs) digest.add("\n" + name + "=" + value);
  return digest.hex();
}

// One stage instance; methods that need the same one share it.
struct Node {
  Kind kind = Kind::dataset;
  std::string key;  ///< digest of the config it depends on
  fs::path folder;  ///< empty for a dataset given as a file
  std::string task;
  std::string label;
  std::string method;     ///< eval: the method's display name (the label is "eval " + it)
  Experiment experiment;  ///< the first method's experiment that needed it
  int dataset = -1, teacher = -1, student = -1;  ///< upstream nodes
  int switch_time = -1;  ///< upstream switch_time stage: resolves sampler.prefix_steps: auto
  /// The upstream nodes that exist, in the order dataset, teacher, switch_time, student.
  std::vector<int> upstream() const {
    std::vector<int> out;
    for (int u : {dataset, teacher, switch_time, student}) {
      if (u >= 0) out.push_back(u);
    }
    return out;
  }
  fs::path file;  ///< a dataset given as a file (dataset.path)
  /// student: the samplers whose jump times it is trained around (distill.t_sampling: windows
  /// with empty jump_times); `auto` prefixes resolve through switch_time.
  std::vector<policy::SamplerSettings> jump_samplers;

  // Filled while running (or from the cache).
  bool done = false;
  bool pending = false;  ///< dry run: would run, so downstream digests are unknown
  fs::path output;       ///< the main output file
  std::string output_digest;
  nlohmann::json summary = nlohmann::json::object();
};

struct Row {
  std::string task, method, sweep_value;
  int eval_node = -1;
};

class Pipeline {
 public:
  Pipeline(const PipelineInput& input, const PipelineOptions& options)
      : input_(input), options_(options) {}

  PipelineResult run();

 private:
  /// --only: the one stage (after checking that its upstream stages have finished).
  PipelineResult run_only();
  /// The stage's id: its folder under the stages' root ("" for a dataset given as a file).
  std::string stage_id(const Node& node) const;
  /// The upstream nodes of `node`, each once, upstream first.
  std::vector<int> ancestors(int node) const;
  /// Under a launcher with several ranks: whether this process is the one that writes.
  bool writes() const { return !group_ || group_->is_main(); }
  Experiment load(const std::vector<std::string>& extra) const {
    std::vector<std::string> overrides = input_.overrides;
    overrides.insert(overrides.end(), extra.begin(), extra.end());
    return load_experiment(input_.file, overrides);
  }
  void plan();
  int add(Node node);
  int plan_method(const std::string& task, const fs::path& task_folder, const Experiment& e,
                  const std::string& method);
  Node new_node(Kind kind, const std::string& task, const Experiment& e) const;
  /// The stages of one method, each returning its node's index (shared when already planned).
  int plan_dataset(const std::string& task, const fs::path& task_folder, const Experiment& e);
  int plan_teacher(const std::string& task, const fs::path& task_folder, const Experiment& e,
                   int d);
  int plan_student(const std::string& task, const fs::path& task_folder, const Experiment& e, int d,
                   int t);
  int plan_eval(const std::string& task, const fs::path& task_folder, const Experiment& e,
                const std::string& method, int model, int switch_node);
  /// The part of a stage key that every trained stage shares: the seed, the device and the
  /// numerics (stage_key.h).
  RunIdentity run_identity(const ExperimentSettings& s) const {
    return {s.runtime.seed, runtime_.device.str(), s.runtime.numerics};
  }
  /// The switch_time stage of e's sampler (prefix_steps: auto) on teacher node t.
  int plan_switch(const std::string& task, const fs::path& task_folder, const Experiment& e, int t);
  /// Runs (or reuses) one stage and records its status in result_.
  void run_node(Node& node, int index, int total) { record(stage(node, index, total, false)); }
  /// Runs (or reuses) one stage and returns its status. `concurrent`: other stages run beside it
  /// (the evaluations, run_evaluations), so its log.txt takes only this thread's messages and its
  /// progress prints plain lines.
  StageStatus stage(Node& node, int index, int total, bool concurrent);
  // The steps of run().
  std::optional<FileLock> open_experiment_folder(std::unique_ptr<ScopedLogFile>& log);
  void log_run_header() const;
  void run_all_stages();
  void collect_artifacts();
  // The steps of stage(): its status row, a dataset given as a file, the stage folder's lock, a
  // dry run's verdict, the run itself (started.json, the kind's work, stage.json).
  StageStatus new_status(const Node& node) const;
  StageStatus file_stage(Node& node, StageStatus status, const std::string& prefix);
  std::optional<FileLock> lock_stage_folder(const Node& node, const std::string& prefix) const;
  StageStatus dry_run_stage(Node& node, StageStatus status, bool has_record,
                            const std::string& resume, bool upstream_pending,
                            const std::string& prefix);
  void execute(Node& node, bool resume, bool concurrent);
  StageStatus run_stage(Node& node, StageStatus status,
                        const std::map<std::string, std::string>& inputs, const std::string& resume,
                        bool concurrent, const std::string& prefix);
  void record(const StageStatus& status);
  /// The evaluation stages `evals` (nodes_ indices), numbered from index + 1: side by side on
  /// runtime.threads threads, one intra-op thread each, when there are several threads and the
  /// device is the CPU (an evaluation's results do not depend on its thread count), else in turn.
  void run_evaluations(const std::vector<size_t>& evals, int index, int total);
  /// <experiment>/.locks/<task>+<stage>.lock for a stage folder of this experiment or of the one
  /// whose stages it uses (run.stages_of): outside the stage folder, which a rerun clears.
  fs::path stage_lock_path(const fs::path& stage) const;
  std::map<std::string, std::string> inputs_of(const Node& node) const;
  bool forced(Kind kind) const;
  std::string resume_state(const Node& node,
                           const std::map<std::string, std::string>& inputs) const;
  void run_dataset(Node& node);
  /// The node's experiment with dataset.path at the dataset stage's output (stored in checkpoints).
  Experiment on_dataset(const Node& node) const;
  void run_teacher(Node& node, bool resume);
  void run_switch_time(Node& node);
  void run_student(Node& node, bool resume);
  void run_eval(Node& node, bool concurrent);
  /// The node's experiment with sampler.prefix_steps: auto replaced by its switch stage's N_s.
  Experiment with_switch_time(const Node& node, Experiment e) const;
  EvaluatedMethod evaluated(const Row& row) const;
  /// digest.json (run_digest.h): the trained stages' weights and results.csv, in one digest.
  void write_digest() const;

  const PipelineInput& input_;
  const PipelineOptions& options_;
  Experiment base_;
  Runtime runtime_;
  fs::path folder_;         ///< the experiment's folder: config, log, results, report
  fs::path stages_folder_;  ///< where its stage folders are (run.stages_of)
  std::vector<Node> nodes_;
  std::map<std::string, int> index_;  ///< kind + key -> node
  std::vector<Row> rows_, sweep_rows_;
  /// The task being planned: the experiments of its rows (methods and sweep points) whose sampler
  /// uses the student; distill.jump_windows: experiment trains one student for all their jumps.
  std::vector<Experiment> task_student_rows_;
  std::vector<std::string> tasks_, methods_;
  PipelineResult result_;
  /// --only of a training stage under several ranks (srun, torchrun): its data-parallel group.
  std::shared_ptr<distributed::ProcessGroup> group_;
  bool check_only_ = false;  ///< --only's upstream stages: must be finished, never run
};

bool Pipeline::forced(Kind kind) const {
  for (const std::string& f : options_.force) {
    if (f == "all" || f == kind_name(kind)) return true;
  }
  return false;
}

int Pipeline::add(Node node) {
  const std::string id = std::string(kind_name(node.kind)) + "/" + node.key;
  const auto it = index_.find(id);
  if (it != index_.end()) return it->second;
  nodes_.push_back(std::move(node));
  index_[id] = static_cast<int>(nodes_.size()) - 1;
  return index_[id];
}

int Pipeline::plan_switch(const std::string& task, const fs::path& task_folder, const Experiment& e,
                          int t) {
  const ExperimentSettings& s = e.settings;
  Node sw;
  sw.kind = Kind::switch_time;
  sw.task = task;
  sw.experiment = e;
  sw.dataset = nodes_[static_cast<size_t>(t)].dataset;
  sw.teacher = t;
  StageKey key("switch_time");
  key.upstream(nodes_[static_cast<size_t>(t)].key);
  if (s.switch_time.source == "env") {
    key.env(s.env);
  } else {
    key.dataset(s.dataset);
  }
  sw.key = key.section("switch", s.switch_time)
               .value("chain", std::to_string(policy::resolved_inference_steps(
                                   s.sampler, s.policy.noise_scheduler)))
               .run(run_identity(s))
               .digest();
  sw.folder = task_folder / ("switch-" + sw.key.substr(0, 12));
  sw.label = "switch time";
  return add(sw);
}

Node Pipeline::new_node(Kind kind, const std::string& task, const Experiment& e) const {
  Node node;
  node.kind = kind;
  node.task = task;
  node.experiment = e;
  return node;
}

int Pipeline::plan_dataset(const std::string& task, const fs::path& task_folder,
                           const Experiment& e) {
  const ExperimentSettings& s = e.settings;
  Node dataset = new_node(Kind::dataset, task, e);
  if (!s.dataset.path.empty()) {
    dataset.file = s.dataset.path;
    std::error_code ec;
    if (!fs::is_regular_file(dataset.file, ec)) {
      throw ConfigError(e.config.origin_of("dataset.path").str() +
                        ": dataset.path: no such file '" + s.dataset.path +
                        "' (make it with `hcp import d3il ...` or `hcp collect ...`, or leave "
                        "dataset.path empty to collect expert demos in the pipeline)");
    }
    dataset.key =
        StageKey("file").text(fs::absolute(dataset.file).lexically_normal().string()).digest();
    dataset.label = "dataset " + s.dataset.path;
  } else {
    dataset.key = StageKey("").env(s.env).section("collect", s.collect).digest();
    dataset.folder = task_folder / ("dataset-" + dataset.key.substr(0, 12));
    dataset.label =
        "dataset (" + std::to_string(s.collect.episodes) + " " + s.env.type + " expert demos)";
  }
  return add(dataset);
}

int Pipeline::plan_teacher(const std::string& task, const fs::path& task_folder,
                           const Experiment& e, int d) {
  const ExperimentSettings& s = e.settings;
  Node teacher = new_node(Kind::teacher, task, e);
  teacher.dataset = d;
  teacher.key = StageKey("teacher")
                    .upstream(nodes_[static_cast<size_t>(d)].key)
                    .dataset(s.dataset)
                    .section("policy", s.policy)
                    .section("train", s.train)
                    .run(run_identity(s))
                    .digest();
  teacher.folder = task_folder / ("teacher-" + teacher.key.substr(0, 12));
  teacher.label = "teacher";
  return add(teacher);
}

int Pipeline::plan_student(const std::string& task, const fs::path& task_folder,
                           const Experiment& e, int d, int t) {
  const ExperimentSettings& s = e.settings;
  Node student = new_node(Kind::student, task, e);
  student.dataset = d;
  student.teacher = t;
  // The samplers matter to distillation only through the jump times the windows are around
  // (and then, with prefix_steps: auto, through the switch time): this method's own, or every
  // student row's of the task (distill.jump_windows).
  StageKey key("student");
  key.upstream(nodes_[static_cast<size_t>(t)].key).dataset(s.dataset).section("distill", s.distill);
  if (s.distill.t_sampling == train::TimeSampling::windows && s.distill.jump_times.empty()) {
    std::vector<Experiment> sources{e};
    if (s.distill.jump_windows == train::JumpWindows::experiment && !task_student_rows_.empty()) {
      sources = task_student_rows_;
    }
    for (const Experiment& source : sources) {
      const policy::SamplerSettings& sampler = source.settings.sampler;
      student.jump_samplers.push_back(sampler);
      key.sampler("jump sampler", sampler);
      if (!sampler.prefix_steps.automatic) continue;
      const int sw = plan_switch(task, task_folder, source, t);
      if (student.switch_time >= 0 && student.switch_time != sw) {
        throw ConfigError(
            "distill.jump_windows: experiment: the methods' prefix_steps: auto come "
            "from different switch-time stages; use distill.jump_windows: sampler "
            "or give distill.jump_times");
      }
      student.switch_time = sw;
      key.value("switch", nodes_[static_cast<size_t>(sw)].key);
    }
  }
  student.key = key.run(run_identity(s)).digest();
  student.folder = task_folder / ("student-" + student.key.substr(0, 12));
  student.label = "student";
  return add(student);
}

int Pipeline::plan_eval(const std::string& task, const fs::path& task_folder, const Experiment& e,
                        const std::string& method, int model, int switch_node) {
  const ExperimentSettings& s = e.settings;
  Node evaluation = new_node(Kind::eval, task, e);
  (nodes_[static_cast<size_t>(model)].kind == Kind::student ? evaluation.student
                                                            : evaluation.teacher) = model;
  evaluation.switch_time = switch_node;
  StageKey key("eval");
  key.upstream(nodes_[static_cast<size_t>(model)].key).sampler("sampler", s.sampler);
  if (switch_node >= 0) key.value("switch", nodes_[static_cast<size_t>(switch_node)].key);
  evaluation.key = key.section("eval", s.eval).env(s.env).run(run_identity(s)).digest();
  // Named by what determines it (the sampler type is in the key), not by the method's display
  // name: another experiment evaluating the same config (an ablation's point) finds it.
  evaluation.folder =
      task_folder / ("eval-" + slug(s.sampler.type) + "-" + evaluation.key.substr(0, 12));
  evaluation.method = method;
  evaluation.label = "eval " + method;
  return add(evaluation);
}

int Pipeline::plan_method(const std::string& task, const fs::path& task_folder, const Experiment& e,
                          const std::string& method) {
  const ExperimentSettings& s = e.settings;
  if (s.runtime.numerics != base_.settings.runtime.numerics) {
    throw ConfigError("method '" + method +
                      "': runtime.numerics is one per run (the experiment's " +
                      base_.settings.runtime.numerics + "), not per method");
  }
  const int d = plan_dataset(task, task_folder, e);
  const int t = plan_teacher(task, task_folder, e, d);
  // sampler.prefix_steps: auto -> the teacher's switch time (docs/switch_time.md), selected once
  // per teacher and switch section; the methods and students that use it depend on it.
  const int switch_node =
      s.sampler.prefix_steps.automatic ? plan_switch(task, task_folder, e, t) : -1;
  const bool student = policy::sampler_registry().needs_student(s.sampler.type);
  const int model = student ? plan_student(task, task_folder, e, d, t) : t;
  return plan_eval(task, task_folder, e, method, model, switch_node);
}

void Pipeline::plan() {
  const ExperimentSettings& s = base_.settings;
  std::vector<TaskSpec> tasks = s.tasks;
  if (tasks.empty()) tasks.push_back({s.env.type, {}});
  std::vector<MethodSpec> methods = s.methods;
  if (methods.empty()) methods.push_back({s.sampler.type, {}});
  const MethodSpec* sweep_base = nullptr;
  if (!s.sweep.empty() && !s.sweep.method.empty()) {
    for (const MethodSpec& m : methods) {
      if (m.name == s.sweep.method) sweep_base = &m;
    }
    if (!sweep_base) {
      throw ConfigError(base_.config.origin_of("sweep.method").str() +
                        ": sweep.method: no method '" + s.sweep.method + "' in methods");
    }
  }
  for (const MethodSpec& m : methods) methods_.push_back(m.name);
  result_.sweep_key = s.sweep.key;
  result_.sweep_method = sweep_base ? sweep_base->name : s.sampler.type;

  for (const TaskSpec& task : tasks) {
    tasks_.push_back(task.name);
    const fs::path task_folder = stages_folder_ / slug(task.name);
    // Every row's experiment first: a student trained for the whole task needs all jump times.
    struct Planned {
      std::string name, sweep_value;
      Experiment e;
    };
    std::vector<Planned> planned;
    for (const MethodSpec& m : methods) {
      std::vector<std::string> extra = task.set.as_overrides();
      const auto more = m.set.as_overrides();
      extra.insert(extra.end(), more.begin(), more.end());
      planned.push_back({m.name, "", load(extra)});
    }
    for (const std::string& value : s.sweep.values) {
      std::vector<std::string> extra = task.set.as_overrides();
      if (sweep_base) {
        const auto more = sweep_base->set.as_overrides();
        extra.insert(extra.end(), more.begin(), more.end());
      }
      extra.push_back(s.sweep.key + "=" + value);
      planned.push_back(
          {result_.sweep_method + " " + s.sweep.key + "=" + value, value, load(extra)});
    }
    task_student_rows_.clear();
    for (const Planned& p : planned) {
      if (policy::sampler_registry().needs_student(p.e.settings.sampler.type)) {
        task_student_rows_.push_back(p.e);
      }
    }
    for (const Planned& p : planned) {
      const int node = plan_method(task.name, task_folder, p.e, p.name);
      (p.sweep_value.empty() ? rows_ : sweep_rows_)
          .push_back({task.name, p.name, p.sweep_value, node});
    }
  }
}

std::map<std::string, std::string> Pipeline::inputs_of(const Node& node) const {
  std::map<std::string, std::string> inputs;
  const auto put = [&](const char* name, int upstream) {
    if (upstream >= 0) inputs[name] = nodes_[static_cast<size_t>(upstream)].output_digest;
  };
  put("dataset", node.dataset);
  put("teacher", node.teacher);
  put("switch_time", node.switch_time);
  put("student", node.student);
  return inputs;
}

std::string Pipeline::resume_state(const Node& node,
                                   const std::map<std::string, std::string>& inputs) const {
  const auto started = read_stage_record(node.folder, "started.json");
  if (forced(node.kind) || !started || started->key != node.key || started->inputs != inputs) {
    return "";
  }
  if (node.kind == Kind::teacher || node.kind == Kind::student) {
    const auto checkpoints = train::run_checkpoints(node.folder / "checkpoints");
    if (!checkpoints.empty()) return checkpoints.back().filename().string();
  }
  return "";
}

namespace {

// Waits for the lock of a stage (another process may be running it) and holds it.
FileLock lock_stage(const fs::path& path, const std::string& prefix) {
  std::string holder;
  if (auto lock = FileLock::try_acquire(path, &holder)) return std::move(*lock);
  spdlog::info("{}: waiting for another hcp run (pid {}) that runs this stage", prefix,
               holder.empty() ? "unknown" : holder);
  return FileLock::acquire(path);
}

}  // namespace

fs::path Pipeline::stage_lock_path(const fs::path& stage) const {
  for (const fs::path& root : {stages_folder_, folder_}) {
    const fs::path relative = stage.lexically_relative(root);
    if (!relative.empty() && *relative.begin() != "..") {
      std::string name = relative.generic_string();
      std::replace(name.begin(), name.end(), '/', '+');
      return root / ".locks" / (name + ".lock");
    }
  }
  return stage.parent_path() / ("." + stage.filename().string() + ".lock");
}

std::string Pipeline::stage_id(const Node& node) const {
  if (node.folder.empty()) return "";
  for (const fs::path& root : {stages_folder_, folder_}) {
    const fs::path relative = node.folder.lexically_relative(root);
    if (!relative.empty() && *relative.begin() != "..") return relative.generic_string();
  }
  return node.folder.generic_string();
}

std::vector<int> Pipeline::ancestors(int node) const {
  std::vector<int> out;
  const std::function<void(int)> visit = [&](int n) {
    const Node& x = nodes_[static_cast<size_t>(n)];
    for (int u : x.upstream()) {
      if (std::find(out.begin(), out.end(), u) != out.end()) continue;
      visit(u);
      out.push_back(u);
    }
  };
  visit(node);
  return out;
}

void Pipeline::record(const StageStatus& status) {
  if (status.state == "cached") ++result_.stages_cached;
  if (status.state == "ran" || status.state == "resumed") ++result_.stages_run;
  result_.stages.push_back(status);
}

StageStatus Pipeline::new_status(const Node& node) const {
  StageStatus status{stage_id(node), {}, kind_name(node.kind), node.task,
                     node.label,     "", node.folder,          0.0};
  for (int u : node.upstream()) {
    if (!nodes_[static_cast<size_t>(u)].folder.empty()) {
      status.needs.push_back(stage_id(nodes_[static_cast<size_t>(u)]));
    }
  }
  return status;
}

StageStatus Pipeline::file_stage(Node& node, StageStatus status, const std::string& prefix) {
  node.output = node.file;
  node.output_digest = digest_file(node.file);
  node.done = true;
  status.state = "file";
  status.folder = node.file;
  spdlog::info("{}: {} (digest {})", prefix, node.file.string(), node.output_digest);
  return status;
}

// One process at a time per stage folder (another experiment may share it: run.stages_of).
// Taken before the cache check, so a stage that another process just finished is cached here.
std::optional<FileLock> Pipeline::lock_stage_folder(const Node& node,
                                                    const std::string& prefix) const {
  std::optional<FileLock> stage_lock;
  if (options_.dry_run || !writes()) return stage_lock;
  stage_lock = lock_stage(stage_lock_path(node.folder), prefix);
  // What a run killed mid-write left (kill -9 gives no chance to clean up); safe under the lock.
  if (const int stale = remove_stale_temporaries(node.folder); stale > 0) {
    spdlog::info("{}: removed {} temporary file(s) of a killed run", prefix, stale);
  }
  return stage_lock;
}

StageStatus Pipeline::dry_run_stage(Node& node, StageStatus status, bool has_record,
                                    const std::string& resume, bool upstream_pending,
                                    const std::string& prefix) {
  node.pending = true;
  if (upstream_pending && has_record) {
    status.state = "would rerun if its inputs change";
  } else if (!resume.empty()) {
    status.state = "would resume from " + resume;
  } else if (forced(node.kind)) {
    status.state = "would run (forced)";
  } else {
    status.state = has_record ? "would run (inputs changed)" : "would run";
  }
  spdlog::info("{}: {} ({})", prefix, status.state, node.folder.string());
  return status;
}

void Pipeline::execute(Node& node, bool resume, bool concurrent) {
  std::optional<ScopedLogFile> log;
  if (writes()) log.emplace(node.folder / "log.txt", concurrent);
  switch (node.kind) {
    case Kind::dataset:
      run_dataset(node);
      break;
    case Kind::teacher:
      run_teacher(node, resume);
      break;
    case Kind::switch_time:
      run_switch_time(node);
      break;
    case Kind::student:
      run_student(node, resume);
      break;
    case Kind::eval:
      run_eval(node, concurrent);
      break;
  }
}

StageStatus Pipeline::run_stage(Node& node, StageStatus status,
                                const std::map<std::string, std::string>& inputs,
                                const std::string& resume, bool concurrent,
                                const std::string& prefix) {
  std::error_code ec;
  if (writes()) {
    if (resume.empty() && fs::exists(node.folder, ec)) fs::remove_all(node.folder);
    fs::create_directories(node.folder);
    StageRecord started{kind_name(node.kind), node.key, inputs, "", "", 0.0, {}};
    write_stage_record(node.folder, started, "started.json");
  }
  if (group_) group_->barrier();  // the folder is ready before any rank trains into it
  spdlog::info("{}: {} ({})", prefix, resume.empty() ? "running" : "resuming from " + resume,
               node.folder.string());

  const auto start = std::chrono::steady_clock::now();
  execute(node, !resume.empty(), concurrent);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  node.done = true;
  if (!writes()) return status;  // rank 0 records the stage
  node.output_digest = output_digest(node.output, node.key, inputs);
  StageRecord finished{
      kind_name(node.kind), node.key, inputs,      fs::relative(node.output, node.folder).string(),
      node.output_digest,   seconds,  node.summary};
  write_stage_record(node.folder, finished);
  status.state = resume.empty() ? "ran" : "resumed";
  status.seconds = seconds;
  spdlog::info("{}: done in {}", prefix, format_duration(seconds));
  return status;
}

StageStatus Pipeline::stage(Node& node, int index, int total, bool concurrent) {
  StageStatus status = new_status(node);
  const std::string prefix = "[" + std::to_string(index) + "/" + std::to_string(total) + "] " +
                             node.task + ": " + node.label;
  // A dataset given as a file: its digest is its identity.
  if (!node.file.empty()) return file_stage(node, status, prefix);
  const std::optional<FileLock> stage_lock = lock_stage_folder(node, prefix);

  bool upstream_pending = false;
  for (int u : node.upstream()) {
    if (nodes_[static_cast<size_t>(u)].pending) upstream_pending = true;
  }
  const std::map<std::string, std::string> inputs = inputs_of(node);
  const auto record = read_stage_record(node.folder);
  const bool cached = !forced(node.kind) && !upstream_pending && record &&
                      record->key == node.key && record->inputs == inputs &&
                      fs::is_regular_file(node.folder / record->output);
  if (cached) {
    node.output = node.folder / record->output;
    node.output_digest = record->output_digest;
    node.summary = record->summary;
    node.done = true;
    status.state = "cached";
    status.seconds = record->seconds;
    spdlog::info("{}: cached ({})", prefix, node.folder.string());
    return status;
  }

  if (check_only_) {
    throw Error("--only " + options_.only + " needs stage " + status.id + " (" + node.label +
                "), which has not finished: run it first (its job comes first in the job "
                "scripts of `hcp run --emit slurm`)");
  }
  std::string resume = upstream_pending ? "" : resume_state(node, inputs);
  if (group_) resume = group_->broadcast_string(resume);  // rank 0's view, before it writes
  if (options_.dry_run) {
    return dry_run_stage(node, status, record.has_value(), resume, upstream_pending, prefix);
  }
  return run_stage(node, status, inputs, resume, concurrent, prefix);
}

void Pipeline::run_evaluations(const std::vector<size_t>& evals, int index, int total) {
  const int workers = std::min<int>(runtime_.threads, static_cast<int>(evals.size()));
  if (workers <= 1 || !runtime_.device.is_cpu() || options_.dry_run || group_) {
    for (size_t i : evals) run_node(nodes_[i], ++index, total);
    return;
  }
  spdlog::info("{} evaluations, {} side by side", evals.size(), workers);
  std::vector<StageStatus> statuses(evals.size());
  run_side_by_side(evals.size(), runtime_.threads, [&](std::size_t j) {
    statuses[j] = stage(nodes_[evals[j]], index + 1 + static_cast<int>(j), total, true);
  });
  for (const StageStatus& status : statuses) record(status);  // in the planned order
}

void Pipeline::run_dataset(Node& node) {
  const ExperimentSettings& s = node.experiment.settings;
  CollectRequest request;
  request.env = s.env;
  request.collect = s.collect;
  request.out = node.folder / "demos.h5";
#ifdef HCP_WITH_OPENCV
  request.figure = node.folder / "demos.png";
#endif
  const CollectSummary c = collect_demonstrations(request);
  spdlog::info("collected {} demonstrations\n{}", c.kept, format_collect_summary(c));
  node.output = request.out;
  node.summary = {
      {"demos", c.kept},
      {"attempts", c.attempts},
      {"expert_success_rate", static_cast<double>(c.successes) / std::max(1, c.attempts)},
      {"modes", c.diversity.distinct_modes},
      {"entropy_bits", c.diversity.entropy_bits},
      {"mean_steps", c.mean_steps},
      {"seconds", c.seconds}};
}

Experiment Pipeline::on_dataset(const Node& node) const {
  Experiment e = node.experiment;
  e.settings.dataset.path = nodes_[static_cast<size_t>(node.dataset)].output.string();
  return e;
}

void Pipeline::run_teacher(Node& node, bool resume) {
  train::TeacherTrainInputs in = teacher_train_inputs(on_dataset(node), runtime_.device);
  in.group = group_;
  in.dist_verify = base_.settings.runtime.dist_verify;
  in.run = RunDir{node.folder};
  if (resume) in.resume_from = train::run_checkpoints(node.folder / "checkpoints").back();
  in.open_run = [&] {
    write_file_atomic(in.run.config(), in.config_yaml);
    return in.run;
  };
  const train::TrainResult r = train::train_teacher(in);
  node.output = node.folder / "teacher.ckpt";
  node.summary = {{"steps", r.steps},
                  {"resumed_from_step", r.start_step},
                  {"last_loss", r.last_loss},
                  {"last_val_loss", std::isfinite(r.last_val_loss) ? nlohmann::json(r.last_val_loss)
                                                                   : nlohmann::json()}};
}

void Pipeline::run_switch_time(Node& node) {
  const Experiment e = on_dataset(node);
  write_file_atomic(node.folder / "config.yaml", e.resolved_yaml());
  SwitchTimeSelection selection(e.settings, nodes_[static_cast<size_t>(node.teacher)].output,
                                runtime_.device);
  const SwitchTimeOutcome o = selection.run(node.folder);
  spdlog::info("{}: {}", node.task, format_switch_time(o));
  node.output = node.folder / "switch_time.json";
  node.summary = switch_time_to_json(o);
}

Experiment Pipeline::with_switch_time(const Node& node, Experiment e) const {
  if (node.switch_time < 0) return e;
  const Node& sw = nodes_[static_cast<size_t>(node.switch_time)];
  e.settings.sampler.prefix_steps.steps = sw.summary.at("prefix_steps").get<std::int64_t>();
  e.settings.sampler.prefix_steps.automatic = false;
  return e;
}

void Pipeline::run_student(Node& node, bool resume) {
  Experiment e = with_switch_time(node, on_dataset(node));
  std::vector<policy::SamplerSettings> jump_samplers;
  if (!node.jump_samplers.empty()) {  // the windows' centres, `auto` resolved by the switch stage
    for (policy::SamplerSettings sampler : node.jump_samplers) {
      if (sampler.prefix_steps.automatic) {
        sampler.prefix_steps.steps = nodes_[static_cast<size_t>(node.switch_time)]
                                         .summary.at("prefix_steps")
                                         .get<std::int64_t>();
        sampler.prefix_steps.automatic = false;
      }
      jump_samplers.push_back(sampler);
    }
    // Every jump time the samplers' plans declare (after a relabel, and each chain time), so
    // that the student's config records what it was trained for.
    e.settings.distill.jump_times =
        train::resolved_jump_times(e.settings.distill, jump_samplers, e.settings.policy);
  }
  train::DistillInputs in = distill_inputs(e, runtime_.device);
  in.jump_samplers = jump_samplers;
  in.group = group_;
  in.dist_verify = base_.settings.runtime.dist_verify;
  in.run = RunDir{node.folder};
  in.teacher = nodes_[static_cast<size_t>(node.teacher)].output;
  if (resume) in.resume_from = train::run_checkpoints(node.folder / "checkpoints").back();
  in.open_run = [&] {
    write_file_atomic(in.run.config(), in.config_yaml);
    return in.run;
  };
  const train::DistillResult r = train::distill_student(in);
  node.output = node.folder / "student.ckpt";
  node.summary = {{"steps", r.steps},
                  {"resumed_from_step", r.start_step},
                  {"last_loss", r.last_loss},
                  {"jump_times", r.jump_times},
                  {"val_times", r.val_times},
                  {"initial_val_ode_mse", r.initial_val_ode_mse},
                  {"final_val_ode_mse", r.final_val_ode_mse},
                  {"denoiser_ode_mse", r.denoiser_ode_mse},
                  {"trajectories", r.trajectories},
                  {"trajectory_seconds", r.trajectory_seconds}};
}

void Pipeline::run_eval(Node& node, bool concurrent) {
  const Experiment e = with_switch_time(node, node.experiment);
  const ExperimentSettings& s = e.settings;
  write_file_atomic(node.folder / "config.yaml", e.resolved_yaml());
  EvaluationCheckpoints checkpoints;
  if (node.student >= 0) checkpoints.student = nodes_[static_cast<size_t>(node.student)].output;
  if (node.teacher >= 0) checkpoints.teacher = nodes_[static_cast<size_t>(node.teacher)].output;
  PolicyEvaluation evaluation(s, checkpoints, runtime_.device);
  const std::string method = node.method;
  spdlog::info("{} on {}: sampler '{}', NFE {}, {} episodes, {} envs per call", method, node.task,
               s.sampler.type, evaluation.nfe(), s.eval.episodes, s.eval.num_envs);
  ProgressSettings progress;
  if (concurrent) progress.terminal = false;  // plain lines: several evaluations print at once
  const EvaluationOutcome out =
      evaluation.run(node.folder, method, {{"method", method}, {"task", node.task}}, progress);
  node.output = node.folder / "eval.json";
  node.summary = {{"sampler", s.sampler.type},
                  {"nfe", evaluation.nfe()},
                  {"metrics", eval::metrics_to_json(out.metrics)},
                  {"latency_batch1", eval::latency_to_json(out.latency)},
                  {"wall_s", out.wall_s}};
  const eval::RolloutMetrics& m = out.metrics;
  spdlog::info(
      "{} on {}: success {:.0f}%, entropy {:.2f} bits, {} modes, NFE {}, {:.2f} ms per "
      "action sequence at batch 1",
      method, node.task, 100.0 * m.success_rate, m.diversity.entropy_bits,
      m.diversity.distinct_modes, evaluation.nfe(), out.latency.median_ms);
}

EvaluatedMethod Pipeline::evaluated(const Row& row) const {
  const Node& node = nodes_[static_cast<size_t>(row.eval_node)];
  EvaluatedMethod out;
  out.task = row.task;
  out.method = row.method;
  out.sweep_value = row.sweep_value;
  out.folder = node.folder;
  out.sampler_type = node.summary.at("sampler").get<std::string>();
  out.nfe = node.summary.at("nfe").get<int>();
  const policy::SamplerSettings sampler = with_switch_time(node, node.experiment).settings.sampler;
  if (!sampler.prefix_steps.automatic) {
    out.switch_time =
        policy::switch_timestep(sampler, node.experiment.settings.policy.noise_scheduler);
  }
  out.relabelled = sampler.relabel_to >= 0 && out.switch_time > sampler.relabel_to;
  out.student = policy::sampler_registry().needs_student(sampler.type);
  if (node.summary.contains("untrained_jump_times")) {
    for (const auto& t : node.summary.at("untrained_jump_times")) {
      out.untrained_jump_times +=
          (out.untrained_jump_times.empty() ? "" : ", ") + std::to_string(t.get<std::int64_t>());
    }
  }
  out.outcome.metrics = eval::metrics_from_json(node.summary.at("metrics"));
  out.outcome.latency = eval::latency_from_json(node.summary.at("latency_batch1"));
  out.outcome.wall_s = node.summary.at("wall_s").get<double>();
  return out;
}

PipelineResult Pipeline::run_only() {
  const auto target = std::find_if(nodes_.begin(), nodes_.end(),
                                   [&](const Node& n) { return stage_id(n) == options_.only; });
  if (target == nodes_.end()) {
    std::vector<std::string> ids;
    for (const Node& n : nodes_) {
      if (!n.folder.empty()) ids.push_back(stage_id(n));
    }
    throw UsageError("--only " + options_.only + ": experiment '" + base_.settings.name +
                     "' has no such stage (its stages: " + join(ids, ", ") + ")");
  }
  const int index = static_cast<int>(target - nodes_.begin());
  const distributed::LaunchEnv env = distributed::read_launch_env();
  if (env.distributed()) {
    if (target->kind != Kind::teacher && target->kind != Kind::student) {
      throw UsageError("--only " + options_.only + ": a " + kind_name(target->kind) +
                       " stage runs in one process, not " + std::to_string(env.world_size) +
                       " (srun --ntasks=1)");
    }
    distributed::RankJoin join =
        distributed::join_ranks(base_.settings.runtime, runtime_.device, env);
    runtime_.device = join.device;
    group_ = std::move(join.group);
  }
  const std::vector<int> upstream = ancestors(index);
  const int total = static_cast<int>(upstream.size()) + 1;
  int k = 0;
  check_only_ = true;
  for (int u : upstream) run_node(nodes_[static_cast<size_t>(u)], ++k, total);
  check_only_ = false;
  run_node(*target, ++k, total);
  // No rank leaves before every rank is done with the group: a rank that found the stage cached
  // would otherwise exit while another still connects (seen as "Connection closed by peer").
  if (group_) group_->barrier();
  return result_;
}

void Pipeline::write_digest() const {
  std::vector<std::pair<std::string, fs::path>> checkpoints, evaluations;
  std::map<std::string, int> seen;  // "<task> <kind>" -> how many so far
  for (const Node& n : nodes_) {
    if (n.kind != Kind::teacher && n.kind != Kind::student && n.kind != Kind::eval) continue;
    const std::string what = n.task + " " + kind_name(n.kind);
    const int k = ++seen[what];
    const std::string name = k == 1 ? what : what + " " + std::to_string(k);
    (n.kind == Kind::eval ? evaluations : checkpoints).emplace_back(name, n.output);
  }
  const RunDigest digest = digest_run(checkpoints, evaluations, folder_ / "results.csv");
  write_run_digest(folder_ / "digest.json", digest);
  spdlog::info(
      "digest {} (numerics {}: the weights of {} trained stage(s), the episodes of {} "
      "evaluation(s) and results.csv; digest.json)",
      digest.pipeline, runtime_.numerics.describe(), checkpoints.size(), evaluations.size());
}

// The experiment folder's lock (held until the run ends, however it ends), its config.yaml
// with the CPU and numerics in its header, and its log.txt.
std::optional<FileLock> Pipeline::open_experiment_folder(std::unique_ptr<ScopedLogFile>& log) {
  const ExperimentSettings& s = base_.settings;
  fs::create_directories(folder_);
  std::string holder;
  std::optional<FileLock> lock = FileLock::try_acquire(folder_ / ".locks" / "run.lock", &holder);
  if (!lock) {
    throw LockedError("experiment '" + s.name + "' is already being run in " + folder_.string() +
                      " by another hcp run (pid " + (holder.empty() ? "unknown" : holder) +
                      "): wait for it to finish, or stop it");
  }
  std::string header =
      "# Resolved configuration of experiment '" + s.name + "'\n# from " + base_.config.source();
  if (!input_.overrides.empty()) header += " with " + join(input_.overrides, " ");
  // The kernels of conv_impl: auto follow the CPU's instruction set (conv_rule.h), and under
  // runtime.numerics: native the floats with them (numerics.h).
  header += "\n# on " + system_info().cpu + " (" + runtime_.numerics.cpu_flags +
            "): hcp's kernels for " + models::cpu_isa_name(models::cpu_isa()) + "\n# numerics " +
            runtime_.numerics.describe();
  write_file_atomic(folder_ / "config.yaml", header + "\n" + base_.resolved_yaml());
  log = std::make_unique<ScopedLogFile>(folder_ / "log.txt");
  return lock;
}

void Pipeline::log_run_header() const {
  const ExperimentSettings& s = base_.settings;
  const SystemInfo info = system_info();
  spdlog::info("experiment '{}' -> {}: {} task(s) x {} method(s){}, {} stages{}", s.name,
               folder_.string(), tasks_.size(), methods_.size(),
               s.sweep.empty() ? "" : " + a sweep of " + std::to_string(s.sweep.values.size()),
               nodes_.size(), options_.dry_run ? " (dry run: nothing runs)" : "");
  spdlog::info("hcp {} | LibTorch {} | device {} | threads {} | seed {} | BLAS {} | CPU {} ({})",
               info.hcp_version, info.torch_version, runtime_.device.str(), runtime_.threads,
               runtime_.seed, info.blas, info.cpu, models::cpu_isa_name(models::cpu_isa()));
  spdlog::info("numerics {} | CPU flags {}", runtime_.numerics.describe(),
               runtime_.numerics.cpu_flags);
  if (info.reference_blas) {
    spdlog::warn("the reference BLAS is in use (about 7x slower): install libopenblas0-openmp");
  }
}

// Every stage in kind order (datasets, teachers, switch times, students), then the evaluations,
// side by side where they can be.
void Pipeline::run_all_stages() {
  std::vector<size_t> order(nodes_.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) {
    return static_cast<int>(nodes_[a].kind) < static_cast<int>(nodes_[b].kind);
  });
  int k = 0;
  std::vector<size_t> evals;  // last in the order: every other stage has finished before them
  for (size_t i : order) {
    if (nodes_[i].kind == Kind::eval) {
      evals.push_back(i);
    } else {
      run_node(nodes_[i], ++k, static_cast<int>(nodes_.size()));
    }
  }
  run_evaluations(evals, k, static_cast<int>(nodes_.size()));
}

// The training stages behind each task's results, for the report's figures.
void Pipeline::collect_artifacts() {
  for (const std::string& task : tasks_) {
    TaskArtifacts a;
    a.task = task;
    for (const Node& n : nodes_) {
      if (n.task != task) continue;
      if (n.kind == Kind::dataset) a.dataset = n.output;
      if (n.kind == Kind::teacher) a.teachers.push_back(n.folder);
      if (n.kind == Kind::student) a.students.push_back(n.folder);
      if (n.kind == Kind::switch_time) {
        a.switch_times.push_back(switch_time_from_json(n.summary));
        a.switch_folders.push_back(n.folder);
      }
    }
    result_.artifacts.push_back(a);
  }
}

PipelineResult Pipeline::run() {
  base_ = load({});
  const ExperimentSettings& s = base_.settings;
  if (!s.run.seeds.empty()) {
    throw UsageError("run.seeds: the pipeline runs one seed; run_seeds (seed_runs.h) runs several");
  }
  runtime_ = apply_runtime(s.runtime);
  folder_ = experiment_dir(s.run, s.name);
  stages_folder_ = s.run.stages_of.empty() ? folder_ : experiment_dir(s.run, s.run.stages_of);
  result_.folder = folder_;
  plan();  // every method's experiment loads (and validates) before anything runs
  if (!options_.only.empty()) return run_only();
  if (const distributed::LaunchEnv env = distributed::read_launch_env(); env.distributed()) {
    throw UsageError("hcp run under " + std::to_string(env.world_size) + " ranks (" + env.launcher +
                     ") trains one stage at a time: give --only STAGE (hcp run "
                     "--emit slurm writes the jobs)");
  }
  std::unique_ptr<ScopedLogFile> log;
  std::optional<FileLock> experiment_lock;  // held until the run ends, however it ends
  if (!options_.dry_run) experiment_lock = open_experiment_folder(log);
  log_run_header();
  run_all_stages();
  if (options_.dry_run) return result_;

  result_.tasks = tasks_;
  result_.methods = methods_;
  for (const Row& row : rows_) result_.results.push_back(evaluated(row));
  for (const Row& row : sweep_rows_) result_.sweep.push_back(evaluated(row));
  collect_artifacts();
  const ReportText text = write_report(result_, base_);
  result_.results_markdown = text.results_markdown;
  write_digest();
  result_.sweep_markdown = text.sweep_markdown;
  return result_;
}

}  // namespace

PipelineResult run_pipeline(const PipelineInput& input, const PipelineOptions& options) {
  for (const std::string& f : options.force) {
    if (f != "all" && f != "dataset" && f != "teacher" && f != "switch_time" && f != "student" &&
        f != "eval") {
      throw UsageError(
          "--force: expected dataset, teacher, switch_time, student, eval or all, got '" + f + "'");
    }
  }
  return Pipeline(input, options).run();
}

}  // namespace hcp::experiment
