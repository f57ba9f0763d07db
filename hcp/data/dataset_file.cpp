#include "hcp/data/dataset_file.h"

#include <ATen/ATen.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <mutex>
#include <optional>
#include <utility>

#include "hcp/core/atomic_file.h"
#include "hcp/core/error.h"
#include "hcp/data/detail/hdf5_io.h"

namespace fs = std::filesystem;

namespace hcp::data {
namespace {

// The HDF5 layer (hcp/data/detail/hdf5_io.h); this file is the robomimic layout on top of it.
using detail::attribute_names;
using detail::child_names;
using detail::create_file;
using detail::create_group;
using detail::dataset_layout;
using detail::fail;
using detail::H5Id;
using detail::hdf5_mutex;
using detail::hdf5_reason;
using detail::is_string_attribute;
using detail::kind_name;
using detail::Layout;
using detail::ObjectKind;
using detail::open_attribute;
using detail::open_file_read_only;
using detail::open_group;
using detail::open_object;
using detail::read_integer_attribute;
using detail::read_string_attribute;
using detail::silence_hdf5;
using detail::write_array;
using detail::write_integer_attribute;
using detail::write_string_attribute;

// ---- layout rules, shared by the writer (from tensors) and the reader (from metadata) ----------

struct EpisodeLayout {
  std::string name;                         // "demo_3"
  std::optional<std::int64_t> num_samples;  // the attr (reader only)
  Layout actions;
  std::map<std::string, Layout> obs;
};

struct CheckedLayout {
  ArrayInfo actions;
  std::vector<ArrayInfo> obs;         // sorted by key
  std::vector<std::int64_t> lengths;  // per episode
};

std::string shape_string(const std::vector<std::int64_t>& dims) {
  std::string out = "[";
  for (std::size_t i = 0; i < dims.size(); ++i) out += (i ? ", " : "") + std::to_string(dims[i]);
  return out + "]";
}

std::vector<std::int64_t> step_shape_of(const std::vector<std::int64_t>& dims) {
  return std::vector<std::int64_t>(dims.begin() + (dims.empty() ? 0 : 1), dims.end());
}

ElementType element_type_of(const std::string& type) {
  return type == "uint8" ? ElementType::kUInt8 : ElementType::kFloat32;
}

void check_no_zero_dims(const std::string& source, const std::string& where, const Layout& layout) {
  for (const std::int64_t d : layout.dims) {
    if (d == 0) fail(source, where, "zero-size dimension in shape " + shape_string(layout.dims));
  }
}

// Checks one episode's own layout: float32 actions [n, Da] with n > 0, num_samples = n, and
// observation keys of plain names, each float32 [n, D...] or a uint8 image [n, H, W, C]; n.
std::int64_t check_episode_layout(const std::string& source, const EpisodeLayout& episode) {
  const std::string group = "data/" + episode.name;

  const std::string actions_where = group + "/actions";
  if (episode.actions.type != "float32") {
    fail(source, actions_where, "expected float32, got " + episode.actions.type);
  }
  if (episode.actions.dims.size() != 2) {
    fail(source, actions_where,
         "expected a 2-D array [n, Da], got shape " + shape_string(episode.actions.dims));
  }
  const std::int64_t n = episode.actions.dims[0];
  if (n == 0) fail(source, actions_where, "no rows (an empty episode)");
  check_no_zero_dims(source, actions_where, episode.actions);
  if (episode.num_samples && *episode.num_samples != n) {
    fail(source, group,
         "num_samples = " + std::to_string(*episode.num_samples) + ", but actions has " +
             std::to_string(n) + " rows");
  }
  if (episode.obs.empty()) fail(source, group + "/obs", "no observation keys");

  for (const auto& [key, layout] : episode.obs) {
    const std::string where = group + "/obs/" + key;
    if (key.empty() || key == "." || key == ".." || key.find('/') != std::string::npos) {
      fail(source, group + "/obs", "invalid key '" + key + "' (must be a plain name, no '/')");
    }
    if (layout.type == "float32") {
      if (layout.dims.size() < 2) {
        fail(source, where, "expected [n, D...], got shape " + shape_string(layout.dims));
      }
    } else if (layout.type == "uint8") {
      if (layout.dims.size() != 4) {
        fail(source, where,
             "expected an image [n, H, W, C], got shape " + shape_string(layout.dims));
      }
    } else {
      fail(source, where, "expected float32 or uint8, got " + layout.type);
    }
    if (layout.dims[0] != n) {
      fail(source, where,
           std::to_string(layout.dims[0]) + " rows, but actions has " + std::to_string(n));
    }
    check_no_zero_dims(source, where, layout);
  }
  return n;
}

// Checks a later episode against the first one (its group `first_group`, its layout in
// `checked`).
void check_episode_like_first(const std::string& source, const EpisodeLayout& episode,
                              const CheckedLayout& checked, const std::string& first_group) {
  const std::string group = "data/" + episode.name;
  const std::string actions_where = group + "/actions";
  // Same keys, types and per-step shapes as the first episode.
  const std::vector<std::int64_t> actions_step = step_shape_of(episode.actions.dims);
  if (actions_step != checked.actions.step_shape) {
    fail(source, actions_where,
         "shape per step " + shape_string(actions_step) + " differs from " + first_group + "'s " +
             shape_string(checked.actions.step_shape));
  }
  for (const ArrayInfo& info : checked.obs) {
    if (episode.obs.count(info.name) == 0) {
      fail(source, group + "/obs/" + info.name, "missing (" + first_group + " has it)");
    }
  }
  for (const auto& [key, layout] : episode.obs) {
    const std::string where = group + "/obs/" + key;
    const std::string& name = key;  // a structured binding cannot be captured in C++17
    const auto info = std::find_if(checked.obs.begin(), checked.obs.end(),
                                   [&](const ArrayInfo& i) { return i.name == name; });
    if (info == checked.obs.end()) fail(source, where, "not in " + first_group);
    if (element_type_of(layout.type) != info->type) {
      fail(source, where,
           layout.type + " differs from " + first_group + "'s " + element_type_name(info->type));
    }
    const std::vector<std::int64_t> step = step_shape_of(layout.dims);
    if (step != info->step_shape) {
      fail(source, where,
           "shape per step " + shape_string(step) + " differs from " + first_group + "'s " +
               shape_string(info->step_shape));
    }
  }
}

// The rules of the header's validate_episodes(), applied episode by episode so that the first
// error reported is in the earliest bad episode; later episodes are compared with the first.
CheckedLayout check_layouts(const std::string& source, const std::vector<EpisodeLayout>& episodes) {
  if (episodes.empty()) throw Error(source + ": no episodes");
  CheckedLayout checked;
  const std::string first_group = "data/" + episodes.front().name;
  for (std::size_t e = 0; e < episodes.size(); ++e) {
    const EpisodeLayout& episode = episodes[e];
    const std::int64_t n = check_episode_layout(source, episode);
    checked.lengths.push_back(n);
    if (e == 0) {
      checked.actions = {"actions", ElementType::kFloat32, step_shape_of(episode.actions.dims)};
      for (const auto& [key, layout] : episode.obs) {
        checked.obs.push_back({key, element_type_of(layout.type), step_shape_of(layout.dims)});
      }
      continue;
    }
    check_episode_like_first(source, episode, checked, first_group);
  }
  return checked;
}

// ---- tensors ------------------------------------------------------------------------------------

std::string tensor_type_name(at::ScalarType type) {
  static constexpr std::pair<at::ScalarType, const char*> names[] = {
      {at::kFloat, "float32"},     {at::kDouble, "float64"}, {at::kHalf, "float16"},
      {at::kBFloat16, "bfloat16"}, {at::kByte, "uint8"},     {at::kChar, "int8"},
      {at::kShort, "int16"},       {at::kInt, "int32"},      {at::kLong, "int64"},
      {at::kBool, "bool"}};
  for (const auto& [t, name] : names) {
    if (t == type) return name;
  }
  return std::string(c10::toString(type));
}

Layout tensor_layout(const at::Tensor& tensor, const std::string& source,
                     const std::string& where) {
  if (!tensor.defined()) fail(source, where, "missing (undefined tensor)");
  return {tensor_type_name(tensor.scalar_type()), tensor.sizes().vec()};
}

// Throws when a float32 array [rows, ...] (contiguous CPU data) holds NaN or Inf, naming the
// first bad row.
void check_finite(const float* data, std::int64_t numel, std::int64_t row_numel,
                  const std::string& source, const std::string& where) {
  for (std::int64_t i = 0; i < numel; ++i) {
    if (!std::isfinite(data[i])) {
      fail(source, where,
           std::string(std::isnan(data[i]) ? "NaN" : "Inf") + " at row " +
               std::to_string(i / row_numel));
    }
  }
}

void check_finite(const at::Tensor& tensor, const std::string& source, const std::string& where) {
  if (tensor.scalar_type() != at::kFloat || tensor.numel() == 0) return;
  const at::Tensor cpu = tensor.cpu().contiguous();
  check_finite(cpu.data_ptr<float>(), cpu.numel(), cpu.numel() / cpu.size(0), source, where);
}

// ---- writer -------------------------------------------------------------------------------------

void check_options(const WriteOptions& options) {
  if (options.compression_level < 0 || options.compression_level > 9) {
    throw ConfigError("dataset compression_level must be 0-9, got " +
                      std::to_string(options.compression_level));
  }
  if (options.lowdim_chunk_rows < 1 || options.image_chunk_rows < 1) {
    throw ConfigError("dataset chunk rows must be >= 1");
  }
}

void check_text(const std::string& value, const std::string& source, const std::string& where) {
  if (value.find('\0') != std::string::npos) fail(source, where, "contains a NUL character");
}

void write_file(const fs::path& temporary, const std::string& source,
                const std::vector<Episode>& episodes, const DatasetMeta& meta,
                const WriteOptions& options) {
  H5Id file = create_file(temporary, source);
  std::int64_t total = 0;
  for (const Episode& episode : episodes) total += episode.length();

  H5Id data = create_group(file.get(), "data", source, "data");
  write_integer_attribute(data.get(), "total", total, source, "data");
  write_string_attribute(data.get(), "env", meta.env, source, "data");
  write_string_attribute(data.get(), "env_args", meta.env_args, source, "data");

  for (std::size_t i = 0; i < episodes.size(); ++i) {
    const Episode& episode = episodes[i];
    const std::string name = "demo_" + std::to_string(i);
    const std::string group_where = "data/" + name;
    H5Id group = create_group(data.get(), name, source, group_where);
    write_array(group.get(), "actions", episode.actions, options, source, group_where + "/actions");
    H5Id obs = create_group(group.get(), "obs", source, group_where + "/obs");
    for (const auto& [key, tensor] : episode.obs) {
      write_array(obs.get(), key, tensor, options, source, group_where + "/obs/" + key);
    }
    write_integer_attribute(group.get(), "num_samples", episode.length(), source, group_where);
    for (const auto& [key, value] : episode.attrs) {
      write_string_attribute(group.get(), key, value, source, group_where);
    }
  }
  data.close();
  if (file.close() < 0) throw Error(source + ": cannot finish writing: " + hdf5_reason());
}

}  // namespace

// ---- public: types, validation, writing ---------------------------------------------------------

const char* element_type_name(ElementType type) {
  return type == ElementType::kUInt8 ? "uint8" : "float32";
}

void validate_episodes(const std::vector<Episode>& episodes, const std::string& source) {
  if (episodes.empty()) throw Error(source + ": no episodes to write");
  std::vector<EpisodeLayout> layouts;
  layouts.reserve(episodes.size());
  for (std::size_t i = 0; i < episodes.size(); ++i) {
    const Episode& episode = episodes[i];
    EpisodeLayout layout;
    layout.name = "demo_" + std::to_string(i);
    const std::string group = "data/" + layout.name;
    layout.actions = tensor_layout(episode.actions, source, group + "/actions");
    for (const auto& [key, tensor] : episode.obs) {
      layout.obs[key] = tensor_layout(tensor, source, group + "/obs/" + key);
    }
    for (const auto& [name, value] : episode.attrs) {
      if (name.empty()) fail(source, group, "attribute with an empty name");
      if (name == "num_samples") {
        fail(source, group, "attribute num_samples is reserved (written from the data)");
      }
      check_text(value, source, group + ": attribute " + name);
    }
    layouts.push_back(std::move(layout));
  }
  check_layouts(source, layouts);
  // Values last: the layout checks are cheap, this reads every float.
  for (std::size_t i = 0; i < episodes.size(); ++i) {
    const std::string group = "data/demo_" + std::to_string(i);
    check_finite(episodes[i].actions, source, group + "/actions");
    for (const auto& [key, tensor] : episodes[i].obs) {
      check_finite(tensor, source, group + "/obs/" + key);
    }
  }
}

void write_dataset(const fs::path& path, const std::vector<Episode>& episodes,
                   const DatasetMeta& meta, const WriteOptions& options) {
  check_options(options);
  const std::string source = path.string();
  validate_episodes(episodes, source);
  check_text(meta.env, source, "data: attribute env");
  check_text(meta.env_args, source, "data: attribute env_args");

  const std::lock_guard<std::mutex> lock(hdf5_mutex());
  silence_hdf5();
  write_path_atomic(path, [&](const fs::path& temporary) {
    write_file(temporary, source, episodes, meta, options);
  });
}

// ---- public: reading ----------------------------------------------------------------------------

struct DatasetFile::Impl {
  struct Demo {
    std::string name;     // "demo_3"
    std::int64_t length;  // n
  };

  fs::path path;
  std::string source;  // path as text, the prefix of every error
  H5Id file;
  DatasetMeta meta;
  std::vector<Demo> demos;  // numeric order
  std::int64_t total = 0;
  ArrayInfo actions;
  std::vector<ArrayInfo> obs;

  // Reads dataset `name` below `group` into a new tensor [n, step_shape...]; float32 data is
  // checked for NaN/Inf.
  at::Tensor read_array(hid_t group, const std::string& name, const ArrayInfo& info, std::int64_t n,
                        const std::string& where) const;
};

namespace {

// The number in "demo_<number>", or nullopt for any other name.
std::optional<std::int64_t> demo_number(const std::string& name) {
  static const std::string kPrefix = "demo_";
  if (name.size() <= kPrefix.size() || name.size() > kPrefix.size() + 18 ||
      name.compare(0, kPrefix.size(), kPrefix) != 0) {
    return std::nullopt;
  }
  std::int64_t number = 0;
  for (std::size_t i = kPrefix.size(); i < name.size(); ++i) {
    if (name[i] < '0' || name[i] > '9') return std::nullopt;
    number = 10 * number + (name[i] - '0');
  }
  return number;
}

EpisodeLayout read_episode_layout(hid_t data, const std::string& name, const std::string& source) {
  const std::string group_where = "data/" + name;
  ObjectKind kind;
  H5Id group = open_object(data, name, &kind);
  if (kind != ObjectKind::kGroup) {
    fail(source, group_where, std::string("expected a group, got ") + kind_name(kind));
  }
  EpisodeLayout layout;
  layout.name = name;

  H5Id num_samples = open_attribute(group.get(), "num_samples");
  if (!num_samples.valid()) fail(source, group_where, "missing attribute num_samples");
  layout.num_samples =
      read_integer_attribute(num_samples.get(), source, group_where + ": attribute num_samples");

  H5Id actions = open_object(group.get(), "actions", &kind);
  if (kind == ObjectKind::kMissing) fail(source, group_where, "no dataset 'actions'");
  if (kind != ObjectKind::kDataset) {
    fail(source, group_where + "/actions",
         std::string("expected a dataset, got ") + kind_name(kind));
  }
  layout.actions = dataset_layout(actions.get(), source, group_where + "/actions");

  H5Id obs = open_object(group.get(), "obs", &kind);
  if (kind == ObjectKind::kMissing) fail(source, group_where, "no group 'obs'");
  if (kind != ObjectKind::kGroup) {
    fail(source, group_where + "/obs", std::string("expected a group, got ") + kind_name(kind));
  }
  for (const std::string& key : child_names(obs.get(), source, group_where + "/obs")) {
    const std::string where = group_where + "/obs/" + key;
    H5Id array = open_object(obs.get(), key, &kind);
    if (kind != ObjectKind::kDataset) {
      fail(source, where, std::string("expected a dataset, got ") + kind_name(kind));
    }
    layout.obs[key] = dataset_layout(array.get(), source, where);
  }
  return layout;
}

}  // namespace

at::Tensor DatasetFile::Impl::read_array(hid_t group, const std::string& name,
                                         const ArrayInfo& info, std::int64_t n,
                                         const std::string& where) const {
  std::vector<std::int64_t> dims = {n};
  dims.insert(dims.end(), info.step_shape.begin(), info.step_shape.end());
  at::Tensor tensor = detail::read_array(group, name, dims, info.type, source, where);
  if (!info.is_image()) {
    check_finite(tensor.data_ptr<float>(), tensor.numel(), info.step_numel(), source, where);
  }
  return tensor;
}

DatasetFile::DatasetFile(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
DatasetFile::DatasetFile(DatasetFile&&) noexcept = default;

DatasetFile& DatasetFile::operator=(DatasetFile&& other) noexcept {
  if (this != &other) {
    std::unique_ptr<Impl> old = std::exchange(impl_, std::move(other.impl_));
    const std::lock_guard<std::mutex> lock(hdf5_mutex());
    old.reset();
  }
  return *this;
}

DatasetFile::~DatasetFile() {
  if (!impl_) return;
  const std::lock_guard<std::mutex> lock(hdf5_mutex());
  impl_.reset();  // closes the file
}

DatasetFile DatasetFile::open(const fs::path& path) {
  // Locked before `impl` exists, so that an exception closes its handles under the lock.
  const std::lock_guard<std::mutex> lock(hdf5_mutex());
  silence_hdf5();
  auto impl = std::make_unique<Impl>();
  impl->path = path;
  impl->source = path.string();
  const std::string& source = impl->source;

  std::error_code ec;
  const fs::file_status status = fs::status(path, ec);
  if (!fs::exists(status)) throw Error(source + ": no such file");
  if (fs::is_directory(status)) throw Error(source + ": is a folder, not an HDF5 file");

  impl->file = open_file_read_only(path, source);

  ObjectKind kind;
  H5Id data = open_object(impl->file.get(), "data", &kind);
  if (kind == ObjectKind::kMissing) {
    throw Error(source + ": no group 'data' (expected the robomimic layout /data/demo_<i>)");
  }
  if (kind != ObjectKind::kGroup) {
    fail(source, "data", std::string("expected a group, got ") + kind_name(kind));
  }

  // Episodes in numeric order: demo_2 before demo_10.
  std::vector<std::pair<std::int64_t, std::string>> numbered;
  for (const std::string& name : child_names(data.get(), source, "data")) {
    if (const auto number = demo_number(name)) numbered.emplace_back(*number, name);
  }
  if (numbered.empty()) fail(source, "data", "no demo_<i> groups");
  std::sort(numbered.begin(), numbered.end());

  std::vector<EpisodeLayout> layouts;
  layouts.reserve(numbered.size());
  for (const auto& entry : numbered) {
    layouts.push_back(read_episode_layout(data.get(), entry.second, source));
  }
  CheckedLayout checked = check_layouts(source, layouts);
  impl->actions = std::move(checked.actions);
  impl->obs = std::move(checked.obs);
  for (std::size_t i = 0; i < layouts.size(); ++i) {
    impl->demos.push_back({layouts[i].name, checked.lengths[i]});
    impl->total += checked.lengths[i];
  }

  H5Id total = open_attribute(data.get(), "total");
  if (!total.valid()) fail(source, "data", "missing attribute total");
  const std::int64_t stored_total =
      read_integer_attribute(total.get(), source, "data: attribute total");
  if (stored_total != impl->total) {
    fail(source, "data",
         "attribute total = " + std::to_string(stored_total) + ", but the episodes have " +
             std::to_string(impl->total) + " steps");
  }
  // env is ours (robomimic keeps the env name inside env_args); env_args is required.
  if (H5Id env = open_attribute(data.get(), "env"); env.valid()) {
    impl->meta.env = read_string_attribute(env.get(), source, "data: attribute env");
  }
  H5Id env_args = open_attribute(data.get(), "env_args");
  if (!env_args.valid()) fail(source, "data", "missing attribute env_args");
  impl->meta.env_args = read_string_attribute(env_args.get(), source, "data: attribute env_args");

  return DatasetFile(std::move(impl));
}

const fs::path& DatasetFile::path() const { return impl_->path; }
const DatasetMeta& DatasetFile::meta() const { return impl_->meta; }
std::size_t DatasetFile::num_episodes() const { return impl_->demos.size(); }
std::int64_t DatasetFile::total_steps() const { return impl_->total; }
const ArrayInfo& DatasetFile::actions_info() const { return impl_->actions; }
const std::vector<ArrayInfo>& DatasetFile::obs_info() const { return impl_->obs; }

std::vector<std::string> DatasetFile::obs_keys() const {
  std::vector<std::string> keys;
  for (const ArrayInfo& info : impl_->obs) keys.push_back(info.name);
  return keys;
}

DatasetLayout DatasetFile::layout() const { return {impl_->path, impl_->actions, impl_->obs}; }

namespace {
void check_index(const std::string& source, std::size_t index, std::size_t count) {
  if (index >= count) {
    throw Error(source + ": episode " + std::to_string(index) + " out of range (" +
                std::to_string(count) + " episodes)");
  }
}
}  // namespace

std::int64_t DatasetFile::episode_length(std::size_t index) const {
  check_index(impl_->source, index, impl_->demos.size());
  return impl_->demos[index].length;
}

const std::string& DatasetFile::episode_name(std::size_t index) const {
  check_index(impl_->source, index, impl_->demos.size());
  return impl_->demos[index].name;
}

Episode DatasetFile::read_episode(std::size_t index) const {
  const Impl& impl = *impl_;
  check_index(impl.source, index, impl.demos.size());
  const Impl::Demo& demo = impl.demos[index];
  const std::string group_where = "data/" + demo.name;

  const std::lock_guard<std::mutex> lock(hdf5_mutex());
  silence_hdf5();
  H5Id group = open_group(impl.file.get(), group_where, impl.source, group_where);

  Episode episode;
  episode.actions =
      impl.read_array(group.get(), "actions", impl.actions, demo.length, group_where + "/actions");
  for (const ArrayInfo& info : impl.obs) {
    episode.obs[info.name] = impl.read_array(group.get(), "obs/" + info.name, info, demo.length,
                                             group_where + "/obs/" + info.name);
  }

  // String attributes become Episode::attrs; num_samples is the data's, other non-string
  // attributes (none in this layout) are skipped.
  for (const std::string& name : attribute_names(group.get(), impl.source, group_where)) {
    if (name == "num_samples") continue;
    H5Id attribute = open_attribute(group.get(), name);
    if (!is_string_attribute(attribute.get())) continue;
    episode.attrs[name] =
        read_string_attribute(attribute.get(), impl.source, group_where + ": attribute " + name);
  }
  return episode;
}

std::vector<Episode> DatasetFile::read_all() const {
  std::vector<Episode> episodes;
  episodes.reserve(num_episodes());
  for (std::size_t i = 0; i < num_episodes(); ++i) episodes.push_back(read_episode(i));
  return episodes;
}

}  // namespace hcp::data
