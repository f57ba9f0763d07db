#include "hcp/data/dataset_file.h"

#include <ATen/ATen.h>
#include <hdf5.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <map>
#include <mutex>
#include <optional>
#include <utility>

#include "hcp/core/atomic_file.h"
#include "hcp/core/error.h"
#include "hcp/core/text.h"

namespace fs = std::filesystem;

namespace hcp::data {
namespace {

// ---- HDF5 plumbing ------------------------------------------------------------------------------

// The serial HDF5 build keeps unguarded global state (error stacks, caches, the ID table), so
// every call into it from this module happens under this lock.
std::mutex& hdf5_mutex() {
  static std::mutex mutex;
  return mutex;
}

// Owns one HDF5 identifier (file, group, dataset, attribute, type, space, property list).
class H5Id {
 public:
  using Closer = herr_t (*)(hid_t);

  H5Id() = default;
  H5Id(hid_t id, Closer closer) : id_(id), closer_(closer) {}
  H5Id(H5Id&& other) noexcept : id_(std::exchange(other.id_, -1)), closer_(other.closer_) {}
  H5Id& operator=(H5Id&& other) noexcept {
    if (this != &other) {
      close();
      id_ = std::exchange(other.id_, -1);
      closer_ = other.closer_;
    }
    return *this;
  }
  H5Id(const H5Id&) = delete;
  H5Id& operator=(const H5Id&) = delete;
  ~H5Id() { close(); }

  hid_t get() const { return id_; }
  bool valid() const { return id_ >= 0; }

  /// Closes now and reports the result (closing a file flushes it, which can fail).
  herr_t close() {
    herr_t rc = 0;
    if (id_ >= 0) rc = closer_(id_);
    id_ = -1;
    return rc;
  }

 private:
  hid_t id_ = -1;
  Closer closer_ = nullptr;
};

// Silences HDF5's own stderr error printing; failures are reported as one hcp::Error line.
void silence_hdf5() { H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr); }

herr_t take_innermost(unsigned /*n*/, const H5E_error2_t* error, void* data) {
  auto* out = static_cast<std::string*>(data);
  if (out->empty() && error != nullptr && error->desc != nullptr) *out = error->desc;
  return 0;
}

// The most specific message on HDF5's error stack (e.g. "truncated file: eof = ..."), then
// clears the stack. Walking upward visits the innermost (most specific) record first.
std::string hdf5_reason() {
  std::string reason;
  H5Ewalk2(H5E_DEFAULT, H5E_WALK_UPWARD, take_innermost, &reason);
  H5Eclear2(H5E_DEFAULT);
  return reason.empty() ? std::string("HDF5 error") : one_line(reason);
}

// numpy-style name of a stored type: "float32", "int64", "uint8", "string", ...
std::string hdf5_type_name(hid_t type) {
  const std::string bits = std::to_string(8 * H5Tget_size(type));
  switch (H5Tget_class(type)) {
    case H5T_FLOAT:
      return "float" + bits;
    case H5T_INTEGER:
      return (H5Tget_sign(type) == H5T_SGN_NONE ? "uint" : "int") + bits;
    case H5T_STRING:
      return "string";
    case H5T_COMPOUND:
      return "compound";
    case H5T_ENUM:
      return "enum";  // h5py stores numpy bool this way
    case H5T_ARRAY:
      return "array";
    case H5T_VLEN:
      return "vlen";
    case H5T_OPAQUE:
      return "opaque";
    case H5T_BITFIELD:
      return "bitfield";
    case H5T_REFERENCE:
      return "reference";
    default:
      return "unknown type";
  }
}

enum class ObjectKind { kMissing, kGroup, kDataset, kOther };

// Opens the object `name` below `location` (any kind) and reports its kind; a missing or
// dangling link gives kMissing and an invalid id.
H5Id open_object(hid_t location, const std::string& name, ObjectKind* kind) {
  *kind = ObjectKind::kMissing;
  if (H5Lexists(location, name.c_str(), H5P_DEFAULT) <= 0) {
    H5Eclear2(H5E_DEFAULT);
    return {};
  }
  H5Id object(H5Oopen(location, name.c_str(), H5P_DEFAULT), H5Oclose);
  if (!object.valid()) {
    H5Eclear2(H5E_DEFAULT);
    return {};
  }
  switch (H5Iget_type(object.get())) {
    case H5I_GROUP:
      *kind = ObjectKind::kGroup;
      break;
    case H5I_DATASET:
      *kind = ObjectKind::kDataset;
      break;
    default:
      *kind = ObjectKind::kOther;
      break;
  }
  return object;
}

const char* kind_name(ObjectKind kind) {
  switch (kind) {
    case ObjectKind::kGroup:
      return "a group";
    case ObjectKind::kDataset:
      return "a dataset";
    default:
      return "another kind of object";
  }
}

// Names of the links directly below `group`, in HDF5's name order.
std::vector<std::string> child_names(hid_t group, const std::string& source,
                                     const std::string& where) {
  H5G_info_t info;
  if (H5Gget_info(group, &info) < 0) {
    throw Error(source + ": " + where + ": cannot list: " + hdf5_reason());
  }
  std::vector<std::string> names;
  names.reserve(info.nlinks);
  for (hsize_t i = 0; i < info.nlinks; ++i) {
    const ssize_t size =
        H5Lget_name_by_idx(group, ".", H5_INDEX_NAME, H5_ITER_INC, i, nullptr, 0, H5P_DEFAULT);
    if (size < 0) throw Error(source + ": " + where + ": cannot list: " + hdf5_reason());
    std::string name(static_cast<std::size_t>(size) + 1, '\0');
    H5Lget_name_by_idx(group, ".", H5_INDEX_NAME, H5_ITER_INC, i, name.data(), name.size(),
                       H5P_DEFAULT);
    name.resize(static_cast<std::size_t>(size));
    names.push_back(std::move(name));
  }
  return names;
}

// Opens attribute `name` of `object`; invalid id when it does not exist.
H5Id open_attribute(hid_t object, const std::string& name) {
  if (H5Aexists(object, name.c_str()) <= 0) {
    H5Eclear2(H5E_DEFAULT);
    return {};
  }
  return H5Id(H5Aopen(object, name.c_str(), H5P_DEFAULT), H5Aclose);
}

// Number of elements in the attribute's dataspace (1 for a scalar).
hssize_t attribute_count(hid_t attribute) {
  H5Id space(H5Aget_space(attribute), H5Sclose);
  return space.valid() ? H5Sget_simple_extent_npoints(space.get()) : -1;
}

// Reads one string attribute, variable-length (h5py's default) or fixed-length (numpy bytes,
// any padding). `where` is e.g. "data/demo_0: attribute source_file".
std::string read_string_attribute(hid_t attribute, const std::string& source,
                                  const std::string& where) {
  H5Id type(H5Aget_type(attribute), H5Tclose);
  if (!type.valid()) throw Error(source + ": " + where + ": " + hdf5_reason());
  if (H5Tget_class(type.get()) != H5T_STRING) {
    throw Error(source + ": " + where + ": expected a string, got " + hdf5_type_name(type.get()));
  }
  const hssize_t count = attribute_count(attribute);
  if (count != 1) {
    throw Error(source + ": " + where + ": expected one string, got " + std::to_string(count));
  }
  // The memory type keeps the file's character set: HDF5 will not convert ASCII <-> UTF-8.
  H5Id memory(H5Tcopy(H5T_C_S1), H5Tclose);
  H5Tset_cset(memory.get(), H5Tget_cset(type.get()));
  if (H5Tis_variable_str(type.get()) > 0) {
    H5Tset_size(memory.get(), H5T_VARIABLE);
    char* value = nullptr;
    if (H5Aread(attribute, memory.get(), &value) < 0) {
      throw Error(source + ": " + where + ": cannot read: " + hdf5_reason());
    }
    std::string result = value != nullptr ? value : "";
    H5free_memory(value);
    return result;
  }
  // Fixed length: convert to a NUL-terminated buffer one byte longer, so that no padding
  // convention (NUL-terminated, NUL-padded, space-padded) loses a character.
  const std::size_t size = H5Tget_size(type.get());
  H5Tset_size(memory.get(), size + 1);
  H5Tset_strpad(memory.get(), H5T_STR_NULLTERM);
  std::string buffer(size + 1, '\0');
  if (H5Aread(attribute, memory.get(), buffer.data()) < 0) {
    throw Error(source + ": " + where + ": cannot read: " + hdf5_reason());
  }
  buffer.resize(std::strlen(buffer.c_str()));
  return buffer;
}

std::int64_t read_integer_attribute(hid_t attribute, const std::string& source,
                                    const std::string& where) {
  H5Id type(H5Aget_type(attribute), H5Tclose);
  if (!type.valid()) throw Error(source + ": " + where + ": " + hdf5_reason());
  if (H5Tget_class(type.get()) != H5T_INTEGER) {
    throw Error(source + ": " + where + ": expected an integer, got " + hdf5_type_name(type.get()));
  }
  if (attribute_count(attribute) != 1) {
    throw Error(source + ": " + where + ": expected a single integer");
  }
  std::int64_t value = 0;
  if (H5Aread(attribute, H5T_NATIVE_INT64, &value) < 0) {
    throw Error(source + ": " + where + ": cannot read: " + hdf5_reason());
  }
  return value;
}

// ---- layout rules, shared by the writer (from tensors) and the reader (from metadata) ----------

// Type and full shape of one array, as found (the type may be one the layout does not allow).
struct Layout {
  std::string type;                // "float32", "uint8", "float64", ...
  std::vector<std::int64_t> dims;  // [n, ...]
};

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

[[noreturn]] void fail(const std::string& source, const std::string& where,
                       const std::string& problem) {
  throw Error(source + ": " + where + ": " + problem);
}

void check_no_zero_dims(const std::string& source, const std::string& where, const Layout& layout) {
  for (const std::int64_t d : layout.dims) {
    if (d == 0) fail(source, where, "zero-size dimension in shape " + shape_string(layout.dims));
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

    checked.lengths.push_back(n);
    if (e == 0) {
      checked.actions = {"actions", ElementType::kFloat32, step_shape_of(episode.actions.dims)};
      for (const auto& [key, layout] : episode.obs) {
        checked.obs.push_back({key, element_type_of(layout.type), step_shape_of(layout.dims)});
      }
      continue;
    }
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
      const auto info = std::find_if(checked.obs.begin(), checked.obs.end(),
                                     [&](const ArrayInfo& i) { return i.name == key; });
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
  return checked;
}

// ---- tensors ------------------------------------------------------------------------------------

std::string tensor_type_name(at::ScalarType type) {
  switch (type) {
    case at::kFloat:
      return "float32";
    case at::kDouble:
      return "float64";
    case at::kHalf:
      return "float16";
    case at::kBFloat16:
      return "bfloat16";
    case at::kByte:
      return "uint8";
    case at::kChar:
      return "int8";
    case at::kShort:
      return "int16";
    case at::kInt:
      return "int32";
    case at::kLong:
      return "int64";
    case at::kBool:
      return "bool";
    default:
      return std::string(c10::toString(type));
  }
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

std::vector<hsize_t> to_hsize(const std::vector<std::int64_t>& dims) {
  return std::vector<hsize_t>(dims.begin(), dims.end());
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

void write_string_attribute(hid_t object, const std::string& name, const std::string& value,
                            const std::string& source, const std::string& where) {
  H5Id type(H5Tcopy(H5T_C_S1), H5Tclose);
  H5Id space(H5Screate(H5S_SCALAR), H5Sclose);
  bool ok = type.valid() && space.valid() && H5Tset_size(type.get(), H5T_VARIABLE) >= 0 &&
            H5Tset_cset(type.get(), H5T_CSET_UTF8) >= 0;
  H5Id attribute;
  if (ok) {
    attribute =
        H5Id(H5Acreate2(object, name.c_str(), type.get(), space.get(), H5P_DEFAULT, H5P_DEFAULT),
             H5Aclose);
    const char* data = value.c_str();
    ok = attribute.valid() && H5Awrite(attribute.get(), type.get(), &data) >= 0;
  }
  if (!ok) fail(source, where + ": attribute " + name, "cannot write: " + hdf5_reason());
}

void write_integer_attribute(hid_t object, const std::string& name, std::int64_t value,
                             const std::string& source, const std::string& where) {
  H5Id space(H5Screate(H5S_SCALAR), H5Sclose);
  H5Id attribute(
      H5Acreate2(object, name.c_str(), H5T_STD_I64LE, space.get(), H5P_DEFAULT, H5P_DEFAULT),
      H5Aclose);
  if (!attribute.valid() || H5Awrite(attribute.get(), H5T_NATIVE_INT64, &value) < 0) {
    fail(source, where + ": attribute " + name, "cannot write: " + hdf5_reason());
  }
}

H5Id create_group(hid_t parent, const std::string& name, const std::string& source,
                  const std::string& where) {
  // No modification times in object headers: the same demonstrations give the same bytes, so
  // the pipeline's cache (which digests files) sees an unchanged dataset as unchanged.
  H5Id properties(H5Pcreate(H5P_GROUP_CREATE), H5Pclose);
  if (properties.valid()) H5Pset_obj_track_times(properties.get(), false);
  H5Id group(H5Gcreate2(parent, name.c_str(), H5P_DEFAULT, properties.get(), H5P_DEFAULT), H5Gclose);
  if (!group.valid()) fail(source, where, "cannot create: " + hdf5_reason());
  return group;
}

// Writes `tensor` ([n, ...] float32 or uint8, validated) as a chunked, compressed dataset.
void write_array(hid_t parent, const std::string& name, const at::Tensor& tensor,
                 const WriteOptions& options, const std::string& source, const std::string& where) {
  const at::Tensor data = tensor.cpu().contiguous();
  const bool image = data.scalar_type() == at::kByte;
  const std::vector<hsize_t> dims = to_hsize(data.sizes().vec());

  // Rows per chunk: the option, capped at n and at ~1 MiB per chunk (HDF5's default chunk
  // cache size, beyond which every partial read decompresses the chunk again).
  const std::int64_t row_bytes = data.numel() / data.size(0) * data.element_size();
  const std::int64_t wanted = image ? options.image_chunk_rows : options.lowdim_chunk_rows;
  const std::int64_t cap = std::max<std::int64_t>(1, (std::int64_t{1} << 20) / row_bytes);
  std::vector<hsize_t> chunk = dims;
  chunk[0] = static_cast<hsize_t>(std::min({wanted, cap, data.size(0)}));

  H5Id space(H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr), H5Sclose);
  H5Id properties(H5Pcreate(H5P_DATASET_CREATE), H5Pclose);
  bool ok = space.valid() && properties.valid() &&
            H5Pset_obj_track_times(properties.get(), false) >= 0 &&
            H5Pset_chunk(properties.get(), static_cast<int>(chunk.size()), chunk.data()) >= 0;
  if (ok && options.shuffle) ok = H5Pset_shuffle(properties.get()) >= 0;
  if (ok && options.compression_level > 0) {
    ok = H5Pset_deflate(properties.get(), static_cast<unsigned>(options.compression_level)) >= 0;
  }
  if (!ok) fail(source, where, "cannot set up the dataset: " + hdf5_reason());

  const hid_t file_type = image ? H5T_STD_U8LE : H5T_IEEE_F32LE;
  const hid_t memory_type = image ? H5T_NATIVE_UINT8 : H5T_NATIVE_FLOAT;
  H5Id dataset(H5Dcreate2(parent, name.c_str(), file_type, space.get(), H5P_DEFAULT,
                          properties.get(), H5P_DEFAULT),
               H5Dclose);
  if (!dataset.valid() ||
      H5Dwrite(dataset.get(), memory_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data.data_ptr()) < 0) {
    fail(source, where, "cannot write: " + hdf5_reason());
  }
}

void write_file(const fs::path& temporary, const std::string& source,
                const std::vector<Episode>& episodes, const DatasetMeta& meta,
                const WriteOptions& options) {
  H5Id creation(H5Pcreate(H5P_FILE_CREATE), H5Pclose);
  if (creation.valid()) H5Pset_obj_track_times(creation.get(), false);  // the root group
  H5Id file(H5Fcreate(temporary.c_str(), H5F_ACC_TRUNC, creation.get(), H5P_DEFAULT), H5Fclose);
  if (!file.valid()) {
    throw Error(source + ": cannot create '" + temporary.string() + "': " + hdf5_reason());
  }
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

bool has_hdf5_signature(const fs::path& path) {
  // The superblock signature sits at offset 0, 512, 1024, 2048, ... (after a user block).
  static const char kSignature[8] = {'\x89', 'H', 'D', 'F', '\r', '\n', '\x1a', '\n'};
  std::error_code ec;
  const std::uintmax_t size = fs::file_size(path, ec);
  std::ifstream in(path, std::ios::binary);
  if (ec || !in) return false;
  for (std::uintmax_t offset = 0; offset + 8 <= size; offset = offset ? 2 * offset : 512) {
    char buffer[8];
    in.seekg(static_cast<std::streamoff>(offset));
    if (!in.read(buffer, 8)) return false;
    if (std::memcmp(buffer, kSignature, 8) == 0) return true;
  }
  return false;
}

// Type and dims of a dataset, from metadata only.
Layout dataset_layout(hid_t dataset, const std::string& source, const std::string& where) {
  H5Id type(H5Dget_type(dataset), H5Tclose);
  H5Id space(H5Dget_space(dataset), H5Sclose);
  if (!type.valid() || !space.valid()) fail(source, where, hdf5_reason());
  Layout layout;
  layout.type = hdf5_type_name(type.get());
  const int rank = H5Sget_simple_extent_ndims(space.get());
  if (rank < 0) fail(source, where, hdf5_reason());
  std::vector<hsize_t> dims(static_cast<std::size_t>(rank));
  H5Sget_simple_extent_dims(space.get(), dims.data(), nullptr);
  layout.dims.assign(dims.begin(), dims.end());
  return layout;
}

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

herr_t collect_attribute_name(hid_t /*location*/, const char* name, const H5A_info_t* /*info*/,
                              void* data) {
  static_cast<std::vector<std::string>*>(data)->emplace_back(name);
  return 0;
}

}  // namespace

at::Tensor DatasetFile::Impl::read_array(hid_t group, const std::string& name,
                                         const ArrayInfo& info, std::int64_t n,
                                         const std::string& where) const {
  H5Id dataset(H5Dopen2(group, name.c_str(), H5P_DEFAULT), H5Dclose);
  if (!dataset.valid()) fail(source, where, "cannot open: " + hdf5_reason());
  std::vector<std::int64_t> dims = {n};
  dims.insert(dims.end(), info.step_shape.begin(), info.step_shape.end());
  // open() validated the shape; checking again guards the buffer below.
  if (dataset_layout(dataset.get(), source, where).dims != dims) {
    fail(source, where, "shape changed since the file was opened");
  }
  const bool image = info.is_image();
  at::Tensor tensor = at::empty(dims, at::TensorOptions().dtype(image ? at::kByte : at::kFloat));
  const hid_t memory_type = image ? H5T_NATIVE_UINT8 : H5T_NATIVE_FLOAT;
  if (H5Dread(dataset.get(), memory_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, tensor.data_ptr()) < 0) {
    fail(source, where, "cannot read: " + hdf5_reason());
  }
  if (!image) {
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

  impl->file = H5Id(H5Fopen(source.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose);
  if (!impl->file.valid()) {
    const std::string reason = hdf5_reason();
    if (!has_hdf5_signature(path)) throw Error(source + ": not an HDF5 file");
    throw Error(source + ": damaged or unreadable HDF5 file: " + reason);
  }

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
  H5Id group(H5Gopen2(impl.file.get(), group_where.c_str(), H5P_DEFAULT), H5Gclose);
  if (!group.valid()) fail(impl.source, group_where, "cannot open: " + hdf5_reason());

  Episode episode;
  episode.actions =
      impl.read_array(group.get(), "actions", impl.actions, demo.length, group_where + "/actions");
  for (const ArrayInfo& info : impl.obs) {
    episode.obs[info.name] = impl.read_array(group.get(), "obs/" + info.name, info, demo.length,
                                             group_where + "/obs/" + info.name);
  }

  // String attributes become Episode::attrs; num_samples is the data's, other non-string
  // attributes (none in this layout) are skipped.
  std::vector<std::string> names;
  if (H5Aiterate2(group.get(), H5_INDEX_NAME, H5_ITER_INC, nullptr, collect_attribute_name,
                  &names) < 0) {
    fail(impl.source, group_where, "cannot list attributes: " + hdf5_reason());
  }
  for (const std::string& name : names) {
    if (name == "num_samples") continue;
    H5Id attribute = open_attribute(group.get(), name);
    H5Id type(H5Aget_type(attribute.get()), H5Tclose);
    if (!type.valid() || H5Tget_class(type.get()) != H5T_STRING) continue;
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
