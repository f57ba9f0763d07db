#include "hcp/data/detail/hdf5_io.h"

#include <ATen/ATen.h>

#include <algorithm>
#include <cstring>
#include <fstream>

#include "hcp/core/text.h"

namespace fs = std::filesystem;

namespace hcp::data::detail {
namespace {

herr_t take_innermost(unsigned /*n*/, const H5E_error2_t* error, void* data) {
  auto* out = static_cast<std::string*>(data);
  if (out->empty() && error != nullptr && error->desc != nullptr) *out = error->desc;
  return 0;
}

// Number of elements in the attribute's dataspace (1 for a scalar).
hssize_t attribute_count(hid_t attribute) {
  H5Id space(H5Aget_space(attribute), H5Sclose);
  return space.valid() ? H5Sget_simple_extent_npoints(space.get()) : -1;
}

std::vector<hsize_t> to_hsize(const std::vector<std::int64_t>& dims) {
  return std::vector<hsize_t>(dims.begin(), dims.end());
}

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

herr_t collect_attribute_name(hid_t /*location*/, const char* name, const H5A_info_t* /*info*/,
                              void* data) {
  static_cast<std::vector<std::string>*>(data)->emplace_back(name);
  return 0;
}

}  // namespace

// ---- plumbing -----------------------------------------------------------------------------------

std::mutex& hdf5_mutex() {
  static std::mutex mutex;
  return mutex;
}

void silence_hdf5() { H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr); }

std::string hdf5_reason() {
  std::string reason;
  H5Ewalk2(H5E_DEFAULT, H5E_WALK_UPWARD, take_innermost, &reason);
  H5Eclear2(H5E_DEFAULT);
  return reason.empty() ? std::string("HDF5 error") : one_line(reason);
}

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

// ---- files, groups, objects ---------------------------------------------------------------------

H5Id create_file(const fs::path& temporary, const std::string& source) {
  H5Id creation(H5Pcreate(H5P_FILE_CREATE), H5Pclose);
  if (creation.valid()) H5Pset_obj_track_times(creation.get(), false);  // the root group
  H5Id file(H5Fcreate(temporary.c_str(), H5F_ACC_TRUNC, creation.get(), H5P_DEFAULT), H5Fclose);
  if (!file.valid()) {
    throw Error(source + ": cannot create '" + temporary.string() + "': " + hdf5_reason());
  }
  return file;
}

H5Id open_file_read_only(const fs::path& path, const std::string& source) {
  H5Id file(H5Fopen(source.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose);
  if (!file.valid()) {
    const std::string reason = hdf5_reason();
    if (!has_hdf5_signature(path)) throw Error(source + ": not an HDF5 file");
    throw Error(source + ": damaged or unreadable HDF5 file: " + reason);
  }
  return file;
}

H5Id create_group(hid_t parent, const std::string& name, const std::string& source,
                  const std::string& where) {
  // No modification times in object headers: the same demonstrations give the same bytes, so
  // the pipeline's cache (which digests files) sees an unchanged dataset as unchanged.
  H5Id properties(H5Pcreate(H5P_GROUP_CREATE), H5Pclose);
  if (properties.valid()) H5Pset_obj_track_times(properties.get(), false);
  H5Id group(H5Gcreate2(parent, name.c_str(), H5P_DEFAULT, properties.get(), H5P_DEFAULT),
             H5Gclose);
  if (!group.valid()) fail(source, where, "cannot create: " + hdf5_reason());
  return group;
}

H5Id open_group(hid_t location, const std::string& name, const std::string& source,
                const std::string& where) {
  H5Id group(H5Gopen2(location, name.c_str(), H5P_DEFAULT), H5Gclose);
  if (!group.valid()) fail(source, where, "cannot open: " + hdf5_reason());
  return group;
}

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
  return kind == ObjectKind::kGroup     ? "a group"
         : kind == ObjectKind::kDataset ? "a dataset"
                                        : "another kind of object";
}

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

// ---- datasets -----------------------------------------------------------------------------------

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

at::Tensor read_array(hid_t group, const std::string& name, const std::vector<std::int64_t>& dims,
                      ElementType type, const std::string& source, const std::string& where) {
  H5Id dataset(H5Dopen2(group, name.c_str(), H5P_DEFAULT), H5Dclose);
  if (!dataset.valid()) fail(source, where, "cannot open: " + hdf5_reason());
  // open() validated the shape; checking again guards the buffer below.
  if (dataset_layout(dataset.get(), source, where).dims != dims) {
    fail(source, where, "shape changed since the file was opened");
  }
  const bool image = type == ElementType::kUInt8;
  at::Tensor tensor = at::empty(dims, at::TensorOptions().dtype(image ? at::kByte : at::kFloat));
  const hid_t memory_type = image ? H5T_NATIVE_UINT8 : H5T_NATIVE_FLOAT;
  if (H5Dread(dataset.get(), memory_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, tensor.data_ptr()) < 0) {
    fail(source, where, "cannot read: " + hdf5_reason());
  }
  return tensor;
}

// ---- attributes ---------------------------------------------------------------------------------

H5Id open_attribute(hid_t object, const std::string& name) {
  if (H5Aexists(object, name.c_str()) <= 0) {
    H5Eclear2(H5E_DEFAULT);
    return {};
  }
  return H5Id(H5Aopen(object, name.c_str(), H5P_DEFAULT), H5Aclose);
}

std::vector<std::string> attribute_names(hid_t object, const std::string& source,
                                         const std::string& where) {
  std::vector<std::string> names;
  const herr_t rc =
      H5Aiterate2(object, H5_INDEX_NAME, H5_ITER_INC, nullptr, collect_attribute_name, &names);
  if (rc < 0) fail(source, where, "cannot list attributes: " + hdf5_reason());
  return names;
}

bool is_string_attribute(hid_t attribute) {
  H5Id type(H5Aget_type(attribute), H5Tclose);
  return type.valid() && H5Tget_class(type.get()) == H5T_STRING;
}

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

}  // namespace hcp::data::detail
