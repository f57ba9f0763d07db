#include "hcp/data/normalizer.h"

#include <torch/torch.h>

#include "hcp/core/atomic_file.h"
#include "hcp/core/error.h"
#include "hcp/core/text.h"

namespace hcp::data {

FieldNormalizer FieldNormalizer::fit_limits(const at::Tensor& data, double range_eps) {
  HCP_CHECK(data.dim() >= 1 && data.size(0) > 0, "fit_limits needs [N, D...] data with N > 0");
  const at::Tensor x = data.to(torch::kFloat64);
  const at::Tensor lo = std::get<0>(x.min(0));
  const at::Tensor hi = std::get<0>(x.max(0));
  const at::Tensor range = hi - lo;
  const at::Tensor constant = range < range_eps;
  // Output range [-1, 1]: scale = 2 / range; constant dims use range 2, i.e. scale 1.
  const at::Tensor scale = 2.0 / torch::where(constant, torch::full_like(range, 2.0), range);
  const at::Tensor offset = torch::where(constant, -lo, -1.0 - scale * lo);
  return FieldNormalizer{scale.to(torch::kFloat32), offset.to(torch::kFloat32)};
}

FieldNormalizer FieldNormalizer::image_range() {
  return FieldNormalizer{torch::full({1}, 2.0f), torch::full({1}, -1.0f)};
}

at::Tensor FieldNormalizer::normalize(const at::Tensor& x) const {
  return x * scale.to(x.device()) + offset.to(x.device());
}

at::Tensor FieldNormalizer::unnormalize(const at::Tensor& y) const {
  return (y - offset.to(y.device())) / scale.to(y.device());
}

Normalizer Normalizer::fit(const std::vector<Episode>& episodes) {
  if (episodes.empty()) throw Error("cannot fit a normalizer on an empty dataset");
  Normalizer normalizer;
  std::vector<at::Tensor> actions;
  for (const auto& e : episodes) actions.push_back(e.actions);
  normalizer.set(kActionKey, FieldNormalizer::fit_limits(torch::cat(actions, 0)));
  for (const auto& [key, first] : episodes.front().obs) {
    if (first.scalar_type() == torch::kUInt8) {
      normalizer.set(key, FieldNormalizer::image_range());
      continue;
    }
    std::vector<at::Tensor> parts;
    for (const auto& e : episodes) {
      const auto it = e.obs.find(key);
      if (it == e.obs.end()) throw Error("observation key '" + key + "' missing in an episode");
      parts.push_back(it->second);
    }
    normalizer.set(key, FieldNormalizer::fit_limits(torch::cat(parts, 0)));
  }
  return normalizer;
}

void Normalizer::set(const std::string& key, FieldNormalizer field) {
  fields_[key] = std::move(field);
}

const FieldNormalizer& Normalizer::at(const std::string& key) const {
  const auto it = fields_.find(key);
  if (it == fields_.end()) {
    throw Error("normalizer has no key '" + key + "' (it has: " + join(keys(), ", ") + ")");
  }
  return it->second;
}

std::vector<std::string> Normalizer::keys() const {
  std::vector<std::string> out;
  for (const auto& entry : fields_) out.push_back(entry.first);
  return out;
}

void Normalizer::save(torch::serialize::OutputArchive& archive, const std::string& prefix) const {
  c10::List<std::string> names;
  for (const auto& [key, field] : fields_) {
    names.push_back(key);
    archive.write(prefix + "." + key + ".scale", field.scale);
    archive.write(prefix + "." + key + ".offset", field.offset);
  }
  archive.write(prefix + ".keys", c10::IValue(names));
}

Normalizer Normalizer::load(torch::serialize::InputArchive& archive, const std::string& prefix) {
  Normalizer normalizer;
  c10::IValue names;
  if (!archive.try_read(prefix + ".keys", names) || !names.isList()) {
    throw Error("no normalizer in this archive (missing '" + prefix + ".keys')");
  }
  for (const c10::IValue& name : names.toListRef()) {
    const std::string key = name.toStringRef();
    FieldNormalizer field;
    if (!archive.try_read(prefix + "." + key + ".scale", field.scale) ||
        !archive.try_read(prefix + "." + key + ".offset", field.offset)) {
      throw Error("normalizer key '" + key + "' is incomplete in this archive");
    }
    if (!field.scale.sizes().equals(field.offset.sizes())) {
      throw Error("normalizer key '" + key + "': scale and offset shapes differ");
    }
    if (!torch::isfinite(field.scale).all().item<bool>() ||
        !torch::isfinite(field.offset).all().item<bool>() || (field.scale == 0).any().item<bool>()) {
      throw Error("normalizer key '" + key + "' holds a zero, NaN or Inf scale/offset");
    }
    normalizer.set(key, std::move(field));
  }
  return normalizer;
}

void Normalizer::save(const std::filesystem::path& path) const {
  write_stream_atomic(path, [&](std::ostream& out) {  // LibTorch's writer must not see a failure
    torch::serialize::OutputArchive archive;
    save(archive);
    archive.save_to(out);
  });
}

Normalizer Normalizer::load(const std::filesystem::path& path) {
  torch::serialize::InputArchive archive;
  try {
    archive.load_from(path.string());
  } catch (const c10::Error& e) {
    throw Error(path.string() + ": not a normalizer/checkpoint archive (" +
                one_line(e.what_without_backtrace()) + ")");
  }
  try {
    return load(archive);
  } catch (const Error& e) {
    throw Error(path.string() + ": " + e.what());
  }
}

}  // namespace hcp::data
