// The HDF5 layer under hcp/data/dataset_file.cpp: owned identifiers, the process-wide lock,
// one-line messages from HDF5's error stack, and files, groups, typed datasets and attributes.
// It knows nothing of the robomimic layout (which groups, arrays and attributes a dataset has,
// and their rules): that is dataset_file.cpp. Internal: included by dataset_file.cpp and
// hdf5_io.cpp only.
//
// Every function here must be called with hdf5_mutex() held (the serial HDF5 library is not
// thread-safe). Failures throw hcp::Error("<source>: <where>: <problem>"), where `source` is the
// file as the user named it and `where` the object inside it, e.g. "data/demo_3/actions".
#pragma once

#include <ATen/core/Tensor.h>
#include <hdf5.h>

#include <cstdint>
#include <filesystem>
#include <mutex>
#include <string>
#include <utility>
#include <vector>

#include "hcp/core/error.h"
#include "hcp/data/dataset_file.h"

namespace hcp::data::detail {

// ---- plumbing -----------------------------------------------------------------------------------

/// The serial HDF5 build keeps unguarded global state (error stacks, caches, the ID table), so
/// every call into it from this module happens under this lock.
std::mutex& hdf5_mutex();

/// Owns one HDF5 identifier (file, group, dataset, attribute, type, space, property list).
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

/// Silences HDF5's own stderr error printing; failures are reported as one hcp::Error line.
void silence_hdf5();

/// The most specific message on HDF5's error stack (e.g. "truncated file: eof = ..."), then
/// clears the stack. Walking upward visits the innermost (most specific) record first.
std::string hdf5_reason();

/// numpy-style name of a stored type: "float32", "int64", "uint8", "string", ...
std::string hdf5_type_name(hid_t type);

/// The one shape of this module's messages: "<source>: <where>: <problem>".
[[noreturn]] inline void fail(const std::string& source, const std::string& where,
                              const std::string& problem) {
  throw Error(source + ": " + where + ": " + problem);
}

// ---- files, groups, objects ---------------------------------------------------------------------

/// Creates (truncates) `temporary` without modification times in the root group's header;
/// `source` is the file the caller is about to write, for messages.
H5Id create_file(const std::filesystem::path& temporary, const std::string& source);

/// Opens `path` read-only; tells "not an HDF5 file" from a damaged one by the file signature.
H5Id open_file_read_only(const std::filesystem::path& path, const std::string& source);

/// Creates group `name` below `parent` (no modification times: the same data, the same bytes).
H5Id create_group(hid_t parent, const std::string& name, const std::string& source,
                  const std::string& where);

/// Opens the group at path `name` below `location`.
H5Id open_group(hid_t location, const std::string& name, const std::string& source,
                const std::string& where);

enum class ObjectKind { kMissing, kGroup, kDataset, kOther };

/// Opens the object `name` below `location` (any kind) and reports its kind; a missing or
/// dangling link gives kMissing and an invalid id.
H5Id open_object(hid_t location, const std::string& name, ObjectKind* kind);

/// "a group", "a dataset", "another kind of object".
const char* kind_name(ObjectKind kind);

/// Names of the links directly below `group`, in HDF5's name order.
std::vector<std::string> child_names(hid_t group, const std::string& source,
                                     const std::string& where);

// ---- datasets -----------------------------------------------------------------------------------

/// Type and full shape of one array, as found (the type may be one the layout does not allow).
struct Layout {
  std::string type;                ///< "float32", "uint8", "float64", ...
  std::vector<std::int64_t> dims;  ///< [n, ...]
};

/// Type and dims of a dataset, from metadata only.
Layout dataset_layout(hid_t dataset, const std::string& source, const std::string& where);

/// Writes `tensor` ([n, ...] float32 or uint8, validated) as a chunked, compressed dataset.
void write_array(hid_t parent, const std::string& name, const at::Tensor& tensor,
                 const WriteOptions& options, const std::string& source, const std::string& where);

/// Reads dataset `name` below `group` into a new CPU tensor of shape `dims` (float32, or uint8
/// for kUInt8); throws when the stored shape is not `dims` (it guards the buffer).
at::Tensor read_array(hid_t group, const std::string& name, const std::vector<std::int64_t>& dims,
                      ElementType type, const std::string& source, const std::string& where);

// ---- attributes ---------------------------------------------------------------------------------

/// Opens attribute `name` of `object`; invalid id when it does not exist.
H5Id open_attribute(hid_t object, const std::string& name);

/// Names of the attributes of `object`, in name order.
std::vector<std::string> attribute_names(hid_t object, const std::string& source,
                                         const std::string& where);

/// Whether `attribute` holds a string (of any length kind); false for an invalid id.
bool is_string_attribute(hid_t attribute);

/// Reads one string attribute, variable-length (h5py's default) or fixed-length (numpy bytes,
/// any padding). `where` is e.g. "data/demo_0: attribute source_file".
std::string read_string_attribute(hid_t attribute, const std::string& source,
                                  const std::string& where);

/// Reads one integer attribute (any stored integer type) as int64.
std::int64_t read_integer_attribute(hid_t attribute, const std::string& source,
                                    const std::string& where);

/// Writes a scalar variable-length UTF-8 string attribute (what h5py writes).
void write_string_attribute(hid_t object, const std::string& name, const std::string& value,
                            const std::string& source, const std::string& where);

/// Writes a scalar int64 attribute.
void write_integer_attribute(hid_t object, const std::string& name, std::int64_t value,
                             const std::string& source, const std::string& where);

}  // namespace hcp::data::detail
