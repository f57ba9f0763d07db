// What an unpickled Python object becomes (the value model of hcp/data/pickle_reader.h): a Value
// tree of plain containers and scalars, with numpy arrays as NdArray (raw little-endian bytes plus
// layout) and typed accessors that convert elements to C order. No decoding of pickle bytes here;
// hcp/data/pickle_reader.h builds these from a stream.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace hcp::pickle {

/// Element type of an NdArray. Data is always little-endian (big-endian arrays are refused).
enum class DType { kBool, kUInt8, kInt8, kInt16, kInt32, kInt64, kFloat32, kFloat64 };

/// numpy's name for a dtype: "float64", "int32", "bool", ...
const char* dtype_name(DType dtype);
/// Bytes per element: 1 for kBool/kUInt8/kInt8, 2, 4 or 8 otherwise.
std::size_t dtype_itemsize(DType dtype);

/// A numpy array as stored in the pickle: raw little-endian bytes plus layout.
/// Invariant (checked when read): data.size() == numel() * dtype_itemsize(dtype).
struct NdArray {
  DType dtype = DType::kFloat64;
  /// One entry per axis; empty for a 0-d array (a numpy scalar), which holds one element.
  std::vector<int64_t> shape;
  /// True when `data` is in column-major (Fortran) order; the to_*() helpers still return
  /// row-major (C) order, so callers never need to look at this.
  bool fortran_order = false;
  /// Raw element bytes exactly as in the file.
  std::string data;

  /// Product of the shape (1 for a 0-d array).
  int64_t numel() const;
  /// shape[0]; throws hcp::Error for a 0-d array.
  int64_t rows() const;
  /// Every element converted to double, in C order (int64 beyond 2^53 loses precision;
  /// bool gives 0/1).
  std::vector<double> to_double() const;
  /// Every element as int64, in C order; only for integer and bool dtypes (throws for floats).
  std::vector<int64_t> to_int64() const;
  /// For messages: "float64 array (101, 3)".
  std::string describe() const;
};

struct DictEntry;

/// One unpickled Python object: None, bool, int (64-bit), float, str, bytes, list, tuple, dict
/// (keys are str or int, insertion order kept), or a numpy array. A numpy scalar such as
/// numpy.float64(1.5) becomes a 0-d NdArray; as_double()/as_int() accept it like a number.
/// The typed accessors throw hcp::Error naming the expected and actual kind.
class Value {
 public:
  enum class Kind { kNone, kBool, kInt, kFloat, kString, kBytes, kList, kTuple, kDict, kNdArray };

  Value();  // None
  Value(const Value& other);
  Value(Value&& other) noexcept;
  Value& operator=(const Value& other);
  Value& operator=(Value&& other) noexcept;
  ~Value();

  static Value none();
  static Value boolean(bool value);
  static Value integer(int64_t value);
  static Value real(double value);
  /// A Python str; holds UTF-8 (or, for a Python 2 str, the raw 8-bit bytes).
  static Value string(std::string value);
  static Value bytes(std::string value);
  static Value list(std::vector<Value> items);
  static Value tuple(std::vector<Value> items);
  /// Entries in insertion order; keys must be str or int and distinct (not checked here).
  static Value dict(std::vector<DictEntry> entries);
  static Value array(NdArray array);

  Kind kind() const { return kind_; }
  /// "None", "bool", "int", "float", "str", "bytes", "list", "tuple", "dict", "ndarray".
  const char* kind_name() const;
  bool is_none() const { return kind_ == Kind::kNone; }
  bool is_dict() const { return kind_ == Kind::kDict; }
  bool is_array() const { return kind_ == Kind::kNdArray; }

  bool as_bool() const;
  /// An int, or a 0-d integer array (numpy integer scalar).
  int64_t as_int() const;
  /// A float or an int, or a 0-d numeric array (numpy scalar).
  double as_double() const;
  const std::string& as_string() const;
  const std::string& as_bytes() const;
  const NdArray& as_array() const;
  /// Elements of a list or a tuple.
  const std::vector<Value>& items() const;
  const std::vector<DictEntry>& entries() const;

  /// Element count of a list, tuple or dict.
  std::size_t size() const;
  /// Element `index` of a list or tuple; throws when out of range.
  const Value& item(std::size_t index) const;
  /// Dict lookup by str key; nullptr when absent (throws if this is not a dict).
  const Value* find(const std::string& key) const;
  bool contains(const std::string& key) const { return find(key) != nullptr; }
  /// Dict lookup by str key; a missing key throws hcp::Error naming it and listing the keys.
  const Value& at(const std::string& key) const;
  /// Dict lookup by int key, same errors as at().
  const Value& at_int(int64_t key) const;

 private:
  void expect(Kind kind) const;

  Kind kind_ = Kind::kNone;
  bool bool_ = false;
  int64_t int_ = 0;
  double float_ = 0.0;
  std::string text_;             // str or bytes
  std::vector<Value> items_;     // list or tuple
  std::vector<DictEntry> dict_;  // dict
  NdArray array_;
};

/// A dict entry; `key` is a str or int Value.
struct DictEntry {
  Value key;
  Value value;
};

}  // namespace hcp::pickle
