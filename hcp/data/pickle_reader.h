// A restricted reader for Python pickles that hold numpy arrays (the D3IL demonstration files).
//
// Why not embed Python: pickle is a small stack machine whose GLOBAL/REDUCE opcodes call any
// importable Python function, so loading an untrusted pickle with Python runs arbitrary code.
// This reader interprets the opcode stream itself and knows only plain containers plus the few
// numpy callables that rebuild an ndarray; it never executes anything from the file. Every other
// global or opcode, and every malformed or truncated stream, is refused with a one-line
// hcp::Error naming the source, the byte offset and the problem.
//
// Supported input: pickle protocols 0-5 restricted to the opcodes below (numpy writes protocol 2-4
// this way; protocol 5 is accepted, but numpy's protocol-5 array form uses
// numpy.core.numeric._frombuffer, which is not allowed).
//   framing/control: PROTO FRAME STOP MARK POP POP_MARK DUP
//   memo:            PUT BINPUT LONG_BINPUT GET BINGET LONG_BINGET MEMOIZE
//   scalars:         NONE NEWTRUE NEWFALSE INT BININT BININT1 BININT2 LONG1 LONG4 BINFLOAT
//   text/bytes:      BINUNICODE SHORT_BINUNICODE BINUNICODE8 BINSTRING SHORT_BINSTRING
//                    BINBYTES SHORT_BINBYTES BINBYTES8
//   containers:      EMPTY_DICT EMPTY_LIST EMPTY_TUPLE TUPLE TUPLE1 TUPLE2 TUPLE3 APPEND APPENDS
//                    SETITEM SETITEMS DICT LIST
//   numpy only:      GLOBAL STACK_GLOBAL REDUCE BUILD, for exactly these globals:
//                    numpy.core.multiarray._reconstruct, numpy._core.multiarray._reconstruct,
//                    numpy.ndarray, numpy.dtype,
//                    numpy.core.multiarray.scalar, numpy._core.multiarray.scalar
// Semantics follow Python: containers are shared by reference while the stream is read (memo,
// DUP, BUILD act on the shared object); the result is then copied into a plain Value tree.
// A structure that contains itself, nests deeper than 1000 levels, or expands through shared
// references far beyond the input size is refused.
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

/// Reads and decodes a whole pickle file; errors name `path`.
Value read_pickle_file(const std::string& path);

/// Decodes a pickle held in memory; errors name `source_name` (e.g. the file it came from).
Value read_pickle_bytes(const std::string& bytes, const std::string& source_name);

}  // namespace hcp::pickle
