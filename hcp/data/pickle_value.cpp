#include "hcp/data/pickle_value.h"

#include <cstring>
#include <utility>

#include "hcp/core/error.h"
#include "hcp/data/detail/pickle_bytes.h"

namespace hcp::pickle {
namespace {

using namespace detail;  // the byte helpers of pickle_bytes.h

float bits_to_float(uint32_t bits) {
  float f;
  std::memcpy(&f, &bits, sizeof f);
  return f;
}

// ---- Element decoding for NdArray ------------------------------------------------------------

template <typename T>
T element_as(const NdArray& array, std::size_t index) {
  const char* p = array.data.data() + index * dtype_itemsize(array.dtype);
  switch (array.dtype) {
    case DType::kBool: return static_cast<T>(p[0] != 0);
    case DType::kUInt8: return static_cast<T>(static_cast<unsigned char>(p[0]));
    case DType::kInt8: return static_cast<T>(load_le_signed(p, 1));
    case DType::kInt16: return static_cast<T>(load_le_signed(p, 2));
    case DType::kInt32: return static_cast<T>(load_le_signed(p, 4));
    case DType::kInt64: return static_cast<T>(load_le_signed(p, 8));
    case DType::kFloat32:
      return static_cast<T>(bits_to_float(static_cast<uint32_t>(load_le(p, 4))));
    case DType::kFloat64: return static_cast<T>(bits_to_double(load_le(p, 8)));
  }
  return T{};
}

// Visits the elements in C (row-major) order, mapping through the Fortran layout if needed.
template <typename T>
std::vector<T> elements_in_c_order(const NdArray& array) {
  const int64_t count = array.numel();
  if (array.data.size() != static_cast<std::size_t>(count) * dtype_itemsize(array.dtype)) {
    throw Error("numpy array: " + std::to_string(array.data.size()) + " data bytes do not match " +
                array.describe());
  }
  std::vector<T> out;
  out.reserve(static_cast<std::size_t>(count));
  if (!array.fortran_order || array.shape.size() < 2) {
    for (int64_t i = 0; i < count; ++i)
      out.push_back(element_as<T>(array, static_cast<std::size_t>(i)));
    return out;
  }
  const std::size_t ndim = array.shape.size();
  std::vector<int64_t> stride(ndim, 1);  // Fortran strides in elements: axis 0 is contiguous
  for (std::size_t axis = 1; axis < ndim; ++axis) {
    stride[axis] = stride[axis - 1] * array.shape[axis - 1];
  }
  std::vector<int64_t> index(ndim, 0);
  int64_t offset = 0;
  for (int64_t i = 0; i < count; ++i) {
    out.push_back(element_as<T>(array, static_cast<std::size_t>(offset)));
    // Odometer increment of the C-order index, last axis fastest.
    for (std::size_t axis = ndim; axis-- > 0;) {
      if (++index[axis] < array.shape[axis]) {
        offset += stride[axis];
        break;
      }
      offset -= stride[axis] * (index[axis] - 1);
      index[axis] = 0;
    }
  }
  return out;
}

bool is_integer(DType dtype) {
  return dtype != DType::kFloat32 && dtype != DType::kFloat64 && dtype != DType::kBool;
}

}  // namespace

// ---- DType / NdArray --------------------------------------------------------------------------

const char* dtype_name(DType dtype) {
  switch (dtype) {
    case DType::kBool: return "bool";
    case DType::kUInt8: return "uint8";
    case DType::kInt8: return "int8";
    case DType::kInt16: return "int16";
    case DType::kInt32: return "int32";
    case DType::kInt64: return "int64";
    case DType::kFloat32: return "float32";
    case DType::kFloat64: return "float64";
  }
  return "?";
}

std::size_t dtype_itemsize(DType dtype) {
  switch (dtype) {
    case DType::kBool:
    case DType::kUInt8:
    case DType::kInt8: return 1;
    case DType::kInt16: return 2;
    case DType::kInt32:
    case DType::kFloat32: return 4;
    case DType::kInt64:
    case DType::kFloat64: return 8;
  }
  return 1;
}

int64_t NdArray::numel() const {
  int64_t count = 1;
  for (const int64_t dim : shape) {
    if (dim < 0 || !checked_mul(count, dim, &count)) {
      throw Error("numpy array: invalid shape " + shape_text(shape));
    }
  }
  return count;
}

int64_t NdArray::rows() const {
  if (shape.empty()) throw Error("numpy array: a 0-d array (scalar) has no rows");
  return shape[0];
}

std::vector<double> NdArray::to_double() const { return elements_in_c_order<double>(*this); }

std::vector<int64_t> NdArray::to_int64() const {
  if (dtype == DType::kFloat32 || dtype == DType::kFloat64) {
    throw Error("numpy array: to_int64() needs an integer or bool array, got " + describe());
  }
  return elements_in_c_order<int64_t>(*this);
}

std::string NdArray::describe() const {
  return std::string(dtype_name(dtype)) + " array " + shape_text(shape);
}

// ---- Value ----------------------------------------------------------------------------------

Value::Value() = default;
Value::Value(const Value& other) = default;
Value::Value(Value&& other) noexcept = default;
Value& Value::operator=(const Value& other) = default;
Value& Value::operator=(Value&& other) noexcept = default;
Value::~Value() = default;

Value Value::none() { return Value(); }

Value Value::boolean(bool value) {
  Value v;
  v.kind_ = Kind::kBool;
  v.bool_ = value;
  return v;
}

Value Value::integer(int64_t value) {
  Value v;
  v.kind_ = Kind::kInt;
  v.int_ = value;
  return v;
}

Value Value::real(double value) {
  Value v;
  v.kind_ = Kind::kFloat;
  v.float_ = value;
  return v;
}

Value Value::string(std::string value) {
  Value v;
  v.kind_ = Kind::kString;
  v.text_ = std::move(value);
  return v;
}

Value Value::bytes(std::string value) {
  Value v;
  v.kind_ = Kind::kBytes;
  v.text_ = std::move(value);
  return v;
}

Value Value::list(std::vector<Value> items) {
  Value v;
  v.kind_ = Kind::kList;
  v.items_ = std::move(items);
  return v;
}

Value Value::tuple(std::vector<Value> items) {
  Value v;
  v.kind_ = Kind::kTuple;
  v.items_ = std::move(items);
  return v;
}

Value Value::dict(std::vector<DictEntry> entries) {
  Value v;
  v.kind_ = Kind::kDict;
  v.dict_ = std::move(entries);
  return v;
}

Value Value::array(NdArray array) {
  Value v;
  v.kind_ = Kind::kNdArray;
  v.array_ = std::move(array);
  return v;
}

const char* Value::kind_name() const {
  switch (kind_) {
    case Kind::kNone: return "None";
    case Kind::kBool: return "bool";
    case Kind::kInt: return "int";
    case Kind::kFloat: return "float";
    case Kind::kString: return "str";
    case Kind::kBytes: return "bytes";
    case Kind::kList: return "list";
    case Kind::kTuple: return "tuple";
    case Kind::kDict: return "dict";
    case Kind::kNdArray: return "ndarray";
  }
  return "?";
}

void Value::expect(Kind kind) const {
  if (kind_ == kind) return;
  Value wanted;
  wanted.kind_ = kind;
  std::string got = kind_name();
  if (kind_ == Kind::kNdArray) got += " (" + array_.describe() + ")";
  throw Error(std::string("pickle value: expected ") + wanted.kind_name() + ", got " + got);
}

bool Value::as_bool() const {
  if (kind_ == Kind::kNdArray && array_.shape.empty() && array_.dtype == DType::kBool) {
    return array_.to_int64()[0] != 0;
  }
  expect(Kind::kBool);
  return bool_;
}

int64_t Value::as_int() const {
  if (kind_ == Kind::kNdArray && array_.shape.empty() && is_integer(array_.dtype)) {
    return array_.to_int64()[0];
  }
  expect(Kind::kInt);
  return int_;
}

double Value::as_double() const {
  if (kind_ == Kind::kInt) return static_cast<double>(int_);
  if (kind_ == Kind::kNdArray && array_.shape.empty() && array_.dtype != DType::kBool) {
    return array_.to_double()[0];
  }
  expect(Kind::kFloat);
  return float_;
}

const std::string& Value::as_string() const {
  expect(Kind::kString);
  return text_;
}

const std::string& Value::as_bytes() const {
  expect(Kind::kBytes);
  return text_;
}

const NdArray& Value::as_array() const {
  expect(Kind::kNdArray);
  return array_;
}

const std::vector<Value>& Value::items() const {
  if (kind_ != Kind::kTuple) expect(Kind::kList);
  return items_;
}

const std::vector<DictEntry>& Value::entries() const {
  expect(Kind::kDict);
  return dict_;
}

std::size_t Value::size() const {
  if (kind_ == Kind::kDict) return dict_.size();
  return items().size();
}

const Value& Value::item(std::size_t index) const {
  const auto& all = items();
  if (index >= all.size()) {
    throw Error(std::string("pickle value: index ") + std::to_string(index) + " out of range for " +
                kind_name() + " of size " + std::to_string(all.size()));
  }
  return all[index];
}

const Value* Value::find(const std::string& key) const {
  for (const auto& entry : entries()) {
    if (entry.key.kind_ == Kind::kString && entry.key.text_ == key) return &entry.value;
  }
  return nullptr;
}

namespace {
// "'robot', 'object', 3 (and 17 more)" for missing-key messages.
std::string list_keys(const std::vector<DictEntry>& entries) {
  constexpr std::size_t kMaxListed = 20;
  std::string out;
  for (std::size_t i = 0; i < entries.size() && i < kMaxListed; ++i) {
    if (i > 0) out += ", ";
    const Value& key = entries[i].key;
    if (key.kind() == Value::Kind::kInt) {
      out += std::to_string(key.as_int());
    } else if (key.kind() == Value::Kind::kString) {
      out += detail::quoted(key.as_string());
    } else {
      out += std::string("<") + key.kind_name() + ">";
    }
  }
  if (entries.size() > kMaxListed) {
    out += " (and " + std::to_string(entries.size() - kMaxListed) + " more)";
  }
  return entries.empty() ? "none" : out;
}
}  // namespace

const Value& Value::at(const std::string& key) const {
  if (const Value* value = find(key)) return *value;
  throw Error("pickle value: missing key " + detail::quoted(key) +
              "; available keys: " + list_keys(dict_));
}

const Value& Value::at_int(int64_t key) const {
  for (const auto& entry : entries()) {
    if (entry.key.kind_ == Kind::kInt && entry.key.int_ == key) return entry.value;
  }
  throw Error("pickle value: missing key " + std::to_string(key) +
              "; available keys: " + list_keys(dict_));
}

}  // namespace hcp::pickle
