#include "hcp/policy/checkpoint.h"

#include <algorithm>
#include <set>

#include "hcp/core/atomic_file.h"
#include "hcp/core/digest.h"
#include "hcp/core/error.h"
#include "hcp/core/text.h"
#include "hcp/core/zip_integrity.h"

namespace fs = std::filesystem;

namespace hcp::policy {
namespace {

constexpr std::int64_t kFormatVersion = 1;

std::string shape_text(at::IntArrayRef sizes) {
  std::vector<std::string> parts;
  for (auto d : sizes) parts.push_back(std::to_string(d));
  return "[" + join(parts, ", ") + "]";
}

// Flat "<prefix>.<dotted name>" entries for every parameter and buffer.
void write_state(torch::serialize::OutputArchive& archive, const std::string& prefix,
                 const torch::nn::Module& module) {
  for (const auto& p : module.named_parameters(true))
    archive.write(prefix + "." + p.key(), p.value());
  for (const auto& b : module.named_buffers(true)) {
    archive.write(prefix + "." + b.key(), b.value(), /*is_buffer=*/true);
  }
}

// The record `key`, which `holds` (an IValue::is... test) must accept.
c10::IValue read_record(torch::serialize::InputArchive& archive, const std::string& key,
                        const fs::path& path, bool (c10::IValue::*holds)() const) {
  c10::IValue value;
  if (!archive.try_read(key, value) || !(value.*holds)()) {
    throw Error(path.string() + ": not an hcp checkpoint (no '" + key + "')");
  }
  return value;
}

std::string read_string(torch::serialize::InputArchive& archive, const std::string& key,
                        const fs::path& path) {
  return read_record(archive, key, path, &c10::IValue::isString).toStringRef();
}

std::int64_t read_int(torch::serialize::InputArchive& archive, const std::string& key,
                      const fs::path& path) {
  return read_record(archive, key, path, &c10::IValue::isInt).toInt();
}

}  // namespace

void save_checkpoint(const fs::path& path, const CheckpointContents& contents,
                     const CheckpointInfo& info) {
  HCP_CHECK(contents.model && contents.normalizer, "a checkpoint needs a model and a normalizer");
  write_stream_atomic(path, [&](std::ostream& out) {  // LibTorch's writer must not see a failure
    torch::NoGradGuard no_grad;
    torch::serialize::OutputArchive archive;
    archive.write("hcp.format", c10::IValue(kFormatVersion));
    archive.write("hcp.kind", c10::IValue(info.kind));
    archive.write("hcp.step", c10::IValue(info.step));
    archive.write("hcp.config", c10::IValue(info.config_yaml));
    archive.write("hcp.shape", c10::IValue(info.shape_json));
    archive.write("hcp.has_ema", c10::IValue(contents.ema != nullptr));
    archive.write("hcp.has_optimizer", c10::IValue(contents.optimizer != nullptr));
    write_state(archive, "model", *contents.model);
    if (contents.ema) write_state(archive, "ema", *contents.ema);
    for (const auto& [name, module] : contents.modules) {
      HCP_CHECK(module && name != "model" && name != "ema" && name != "optimizer" &&
                    name != "normalizer" && name != "hcp",
                "checkpoint module name '" << name << "' is reserved or has no module");
      archive.write("hcp.has_" + name, c10::IValue(true));
      write_state(archive, name, *module);
    }
    if (contents.optimizer) {
      torch::serialize::OutputArchive nested;
      contents.optimizer->save(nested);
      archive.write("optimizer", nested);
    }
    contents.normalizer->save(archive);
    archive.save_to(out);
  });
}

Checkpoint Checkpoint::open(const fs::path& path) {
  Checkpoint checkpoint;
  checkpoint.path_ = path;
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) throw Error("checkpoint '" + path.string() + "' not found");
  try {
    verify_zip_records(path);  // LibTorch's reader does not check the records' CRC-32
  } catch (const ZipError& e) {
    if (e.kind() == ZipError::Kind::corrupt_record) throw;
    throw Error(path.string() +
                ": not a readable checkpoint (truncated or not a LibTorch archive: " + e.problem() +
                ")");
  }
  try {
    checkpoint.archive_.load_from(path.string());
  } catch (const c10::Error& e) {
    throw Error(path.string() +
                ": not a readable checkpoint (truncated or not a LibTorch "
                "archive): " +
                one_line(e.what_without_backtrace()).substr(0, 200));
  }
  auto& archive = checkpoint.archive_;
  const std::int64_t version = read_int(archive, "hcp.format", path);
  if (version != kFormatVersion) {
    throw Error(path.string() + ": checkpoint format " + std::to_string(version) +
                " is not supported (this build reads format " + std::to_string(kFormatVersion) +
                ")");
  }
  checkpoint.info_.kind = read_string(archive, "hcp.kind", path);
  checkpoint.info_.step = read_int(archive, "hcp.step", path);
  checkpoint.info_.config_yaml = read_string(archive, "hcp.config", path);
  checkpoint.info_.shape_json = read_string(archive, "hcp.shape", path);
  c10::IValue flag;
  checkpoint.has_ema_ = archive.try_read("hcp.has_ema", flag) && flag.isBool() && flag.toBool();
  checkpoint.has_optimizer_ =
      archive.try_read("hcp.has_optimizer", flag) && flag.isBool() && flag.toBool();
  try {
    checkpoint.normalizer_ = data::Normalizer::load(archive);
  } catch (const Error& e) {
    throw Error(path.string() + ": " + e.what());
  }
  return checkpoint;
}

void Checkpoint::load_state(const std::string& prefix, torch::nn::Module& module) {
  torch::NoGradGuard no_grad;
  std::vector<std::string> problems;
  std::vector<std::string> nonfinite;  // tensors with a NaN or Inf: corrupt, or saved diverged
  std::set<std::string> expected;
  const auto load_one = [&](const std::string& name, torch::Tensor& target, bool is_buffer) {
    const std::string key = prefix + "." + name;
    expected.insert(key);
    torch::Tensor stored;
    if (!archive_.try_read(key, stored, is_buffer)) {
      problems.push_back("'" + name + "' is missing from the checkpoint");
      return;
    }
    if (!stored.sizes().equals(target.sizes())) {
      problems.push_back("'" + name + "' has shape " + shape_text(stored.sizes()) +
                         " in the checkpoint but " + shape_text(target.sizes()) + " in the model");
      return;
    }
    if (stored.is_floating_point() && !torch::isfinite(stored).all().item<bool>()) {
      nonfinite.push_back(key);
      return;
    }
    target.copy_(stored);
  };
  for (auto& p : module.named_parameters(true)) load_one(p.key(), p.value(), false);
  for (auto& b : module.named_buffers(true)) load_one(b.key(), b.value(), true);
  for (const auto& key : archive_.keys()) {
    if (key.rfind(prefix + ".", 0) == 0 && !expected.count(key)) {
      problems.push_back("the checkpoint has '" + key.substr(prefix.size() + 1) +
                         "' that the model lacks");
    }
  }
  if (!problems.empty()) {
    std::string text = problems.front();
    for (size_t i = 1; i < problems.size() && i < 3; ++i) text += "; " + problems[i];
    if (problems.size() > 3) text += "; and " + std::to_string(problems.size() - 3) + " more";
    throw Error(path_.string() + ": does not match the model built from the config (" + text +
                "): was it written with another policy config or dataset?");
  }
  if (!nonfinite.empty()) {
    throw Error(
        path_.string() + ": '" + nonfinite.front() + "'" +
        (nonfinite.size() > 1 ? " and " + std::to_string(nonfinite.size() - 1) + " more" : "") +
        " hold NaN or Inf values: the file is corrupt or was saved from a diverged run");
  }
}

std::string Checkpoint::weights_digest() {
  std::vector<std::string> keys = archive_.keys();
  std::sort(keys.begin(), keys.end());
  Digest digest;
  for (const std::string& key : keys) {
    if (key.rfind("hcp.", 0) == 0 || key.rfind("optimizer", 0) == 0 ||
        key.rfind("normalizer", 0) == 0) {
      continue;
    }
    torch::Tensor t;
    try {
      if (!archive_.try_read(key, t) || !t.defined()) continue;
    } catch (const c10::Error&) {
      continue;  // not a tensor record
    }
    const torch::Tensor c = t.contiguous();
    digest.add(key + " " + std::string(c10::toString(c.scalar_type())) + " " +
               shape_text(c.sizes()) + "\n");
    digest.add(std::string_view(static_cast<const char*>(c.data_ptr()),
                                static_cast<std::size_t>(c.numel()) * c.element_size()));
  }
  return digest.hex();
}

void Checkpoint::load_model(torch::nn::Module& module) { load_state("model", module); }

void Checkpoint::load_ema(torch::nn::Module& module) {
  if (!has_ema_) throw Error(path_.string() + ": the checkpoint holds no EMA model");
  load_state("ema", module);
}

void Checkpoint::load_optimizer(torch::optim::Optimizer& optimizer) {
  if (!has_optimizer_) throw Error(path_.string() + ": the checkpoint holds no optimizer state");
  torch::serialize::InputArchive nested;
  if (!archive_.try_read("optimizer", nested)) {
    throw Error(path_.string() + ": the optimizer state is missing");
  }
  try {
    optimizer.load(nested);
  } catch (const c10::Error& e) {
    throw Error(path_.string() + ": optimizer state does not match the model (" +
                one_line(e.what_without_backtrace()).substr(0, 200) + ")");
  }
}

bool Checkpoint::has_module(const std::string& name) {
  c10::IValue flag;
  return archive_.try_read("hcp.has_" + name, flag) && flag.isBool() && flag.toBool();
}

void Checkpoint::load_module(const std::string& name, torch::nn::Module& module) {
  if (!has_module(name)) {
    throw Error(path_.string() + ": the " + info_.kind + " checkpoint holds no '" + name +
                "' model");
  }
  load_state(name, module);
}

}  // namespace hcp::policy
