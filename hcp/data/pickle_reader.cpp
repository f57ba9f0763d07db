#include "hcp/data/pickle_reader.h"

#include <array>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <memory>
#include <sstream>
#include <unordered_map>
#include <utility>

#include "hcp/core/error.h"
#include "hcp/data/detail/pickle_bytes.h"

namespace hcp::pickle {
namespace {

using namespace detail;  // the byte helpers of pickle_bytes.h

// ---- Small helpers --------------------------------------------------------------------------

// Pickle opcode names (protocols 0-5), for messages about refused or malformed opcodes.
const char* opcode_name(unsigned char op) {
  switch (op) {
    case '(': return "MARK";
    case '.': return "STOP";
    case '0': return "POP";
    case '1': return "POP_MARK";
    case '2': return "DUP";
    case 'F': return "FLOAT";
    case 'I': return "INT";
    case 'J': return "BININT";
    case 'K': return "BININT1";
    case 'L': return "LONG";
    case 'M': return "BININT2";
    case 'N': return "NONE";
    case 'P': return "PERSID";
    case 'Q': return "BINPERSID";
    case 'R': return "REDUCE";
    case 'S': return "STRING";
    case 'T': return "BINSTRING";
    case 'U': return "SHORT_BINSTRING";
    case 'V': return "UNICODE";
    case 'X': return "BINUNICODE";
    case 'a': return "APPEND";
    case 'b': return "BUILD";
    case 'c': return "GLOBAL";
    case 'd': return "DICT";
    case '}': return "EMPTY_DICT";
    case 'e': return "APPENDS";
    case 'g': return "GET";
    case 'h': return "BINGET";
    case 'i': return "INST";
    case 'j': return "LONG_BINGET";
    case 'l': return "LIST";
    case ']': return "EMPTY_LIST";
    case 'o': return "OBJ";
    case 'p': return "PUT";
    case 'q': return "BINPUT";
    case 'r': return "LONG_BINPUT";
    case 's': return "SETITEM";
    case 't': return "TUPLE";
    case ')': return "EMPTY_TUPLE";
    case 'u': return "SETITEMS";
    case 'G': return "BINFLOAT";
    case 'B': return "BINBYTES";
    case 'C': return "SHORT_BINBYTES";
    case 0x80: return "PROTO";
    case 0x81: return "NEWOBJ";
    case 0x82: return "EXT1";
    case 0x83: return "EXT2";
    case 0x84: return "EXT4";
    case 0x85: return "TUPLE1";
    case 0x86: return "TUPLE2";
    case 0x87: return "TUPLE3";
    case 0x88: return "NEWTRUE";
    case 0x89: return "NEWFALSE";
    case 0x8a: return "LONG1";
    case 0x8b: return "LONG4";
    case 0x8c: return "SHORT_BINUNICODE";
    case 0x8d: return "BINUNICODE8";
    case 0x8e: return "BINBYTES8";
    case 0x8f: return "EMPTY_SET";
    case 0x90: return "ADDITEMS";
    case 0x91: return "FROZENSET";
    case 0x92: return "NEWOBJ_EX";
    case 0x93: return "STACK_GLOBAL";
    case 0x94: return "MEMOIZE";
    case 0x95: return "FRAME";
    case 0x96: return "BYTEARRAY8";
    case 0x97: return "NEXT_BUFFER";
    case 0x98: return "READONLY_BUFFER";
    default: return nullptr;
  }
}

// numpy's dtype codes for the element types we decode ('<f8' etc. without the byte order).
bool dtype_from_code(const std::string& code, DType* out) {
  static const std::pair<const char*, DType> kCodes[] = {
      {"b1", DType::kBool},    {"u1", DType::kUInt8},   {"i1", DType::kInt8},
      {"i2", DType::kInt16},   {"i4", DType::kInt32},   {"i8", DType::kInt64},
      {"f4", DType::kFloat32}, {"f8", DType::kFloat64},
  };
  for (const auto& entry : kCodes) {
    if (code == entry.first) {
      *out = entry.second;
      return true;
    }
  }
  return false;
}

// ---- The unpickler's object graph -----------------------------------------------------------
//
// While the stream is read, objects must behave like Python objects: the memo, DUP and BUILD
// refer to one shared object (numpy memoizes a dtype before BUILD sets its byte order and later
// arrays fetch it from the memo). So the stack holds shared nodes; the finished graph is copied
// into a Value tree at STOP.

enum class NodeKind {
  // clang-format off
  kNone, kBool, kInt, kFloat, kString, kBytes, kList, kTuple, kDict, kArray,
  // clang-format on
  kGlobal,        // one of the whitelisted numpy callables/classes
  kDType,         // numpy.dtype(code, align, copy), byte order set by BUILD
  kPendingArray,  // _reconstruct(ndarray, (0,), b'b'), contents set by BUILD
};

enum class NumpyGlobal { kReconstruct, kNdArrayType, kDTypeType, kScalar };

struct Node;
using NodePtr = std::shared_ptr<Node>;

// Keeps SETITEM O(1) and gives Python's "same key replaces the value in place" semantics.
struct DictIndex {
  std::unordered_map<std::string, std::size_t> by_string;
  std::unordered_map<int64_t, std::size_t> by_int;
};

struct Node {
  NodeKind kind = NodeKind::kNone;
  std::size_t offset = 0;  // byte offset of the opcode that created it, for messages
  bool flag = false;       // bool value; for kDType: BUILD has run
  bool visiting = false;   // set while converting, to detect self-containing structures
  int64_t integer = 0;
  double real = 0.0;
  std::string text;  // str, bytes, or the dtype code
  NumpyGlobal global = NumpyGlobal::kReconstruct;
  DType dtype = DType::kFloat64;
  std::vector<NodePtr> items;                        // list, tuple
  std::vector<std::pair<NodePtr, NodePtr>> entries;  // dict
  std::unique_ptr<DictIndex> index;                  // dict
  std::unique_ptr<NdArray> array;                    // kArray
};

const char* node_kind_name(const Node& node) {
  switch (node.kind) {
    case NodeKind::kNone: return "None";
    case NodeKind::kBool: return "bool";
    case NodeKind::kInt: return "int";
    case NodeKind::kFloat: return "float";
    case NodeKind::kString: return "str";
    case NodeKind::kBytes: return "bytes";
    case NodeKind::kList: return "list";
    case NodeKind::kTuple: return "tuple";
    case NodeKind::kDict: return "dict";
    case NodeKind::kArray: return "numpy array";
    case NodeKind::kGlobal: return "numpy global";
    case NodeKind::kDType: return "numpy dtype";
    case NodeKind::kPendingArray: return "unfinished numpy array";
  }
  return "?";
}

struct AllowedGlobal {
  const char* module;
  const char* name;
  NumpyGlobal kind;
};

// The complete whitelist. numpy 2 moved numpy.core to numpy._core; both spellings appear.
constexpr AllowedGlobal kAllowedGlobals[] = {
    {"numpy.core.multiarray", "_reconstruct", NumpyGlobal::kReconstruct},
    {"numpy._core.multiarray", "_reconstruct", NumpyGlobal::kReconstruct},
    {"numpy", "ndarray", NumpyGlobal::kNdArrayType},
    {"numpy", "dtype", NumpyGlobal::kDTypeType},
    {"numpy.core.multiarray", "scalar", NumpyGlobal::kScalar},
    {"numpy._core.multiarray", "scalar", NumpyGlobal::kScalar},
};

constexpr int kMaxDepth = 1000;

// ---- The interpreter ------------------------------------------------------------------------

class Unpickler {
 public:
  Unpickler(const std::string& input, const std::string& source) : in_(input), source_(source) {
    none_ = make(NodeKind::kNone);
    true_ = make(NodeKind::kBool);
    true_->flag = true;
    false_ = make(NodeKind::kBool);
  }

  // Break every edge first so that freeing a deep or cyclic graph never recurses.
  ~Unpickler() {
    for (const auto& node : all_nodes_) {
      node->items.clear();
      node->entries.clear();
    }
  }

  Unpickler(const Unpickler&) = delete;
  Unpickler& operator=(const Unpickler&) = delete;

  Value run();

 private:
  [[noreturn]] void fail(const std::string& what, const std::string& why = "") const {
    std::string message = source_ + ": " + what + " at byte " + std::to_string(op_offset_);
    if (!why.empty()) message += ": " + why;
    throw Error(message);
  }
  [[noreturn]] void fail_node(const Node& node, const std::string& what) const {
    throw Error(source_ + ": " + what + " (object created at byte " + std::to_string(node.offset) +
                ")");
  }

  std::string op() const {
    const char* name = opcode_name(op_code_);
    return name != nullptr ? name : "opcode";
  }

  NodePtr make(NodeKind kind) {
    auto node = std::make_shared<Node>();
    node->kind = kind;
    node->offset = op_offset_;
    all_nodes_.push_back(node);
    return node;
  }

  // -- input
  std::size_t remaining() const { return in_.size() - pos_; }
  void need(uint64_t n) const {
    if (n > remaining()) {
      fail("truncated pickle: " + op() + " needs " + std::to_string(n) + " more bytes but only " +
           std::to_string(remaining()) + " remain");
    }
  }
  const char* take(uint64_t n) {
    need(n);
    const char* p = in_.data() + pos_;
    pos_ += static_cast<std::size_t>(n);
    return p;
  }
  uint64_t read_uint(std::size_t n) { return load_le(take(n), n); }
  std::string read_string(uint64_t n) {
    const char* p = take(n);
    return std::string(p, static_cast<std::size_t>(n));
  }
  // Text-protocol argument: everything up to the next newline.
  std::string read_line() {
    const auto end = in_.find('\n', pos_);
    if (end == std::string::npos) fail("truncated pickle: " + op() + " argument has no newline");
    std::string line = in_.substr(pos_, end - pos_);
    pos_ = end + 1;
    return line;
  }
  int64_t parse_decimal(const std::string& text) const {
    std::size_t i = 0;
    bool negative = false;
    if (i < text.size() && (text[i] == '-' || text[i] == '+')) negative = text[i++] == '-';
    if (i == text.size()) fail(op() + " has a malformed decimal argument " + detail::quoted(text));
    uint64_t magnitude = 0;
    const uint64_t limit = negative ? uint64_t{1} << 63 : (uint64_t{1} << 63) - 1;
    for (; i < text.size(); ++i) {
      if (text[i] < '0' || text[i] > '9') {
        fail(op() + " has a malformed decimal argument " + detail::quoted(text));
      }
      const auto digit = static_cast<uint64_t>(text[i] - '0');
      if (magnitude > (limit - digit) / 10) fail(op() + " value does not fit in 64 bits");
      magnitude = magnitude * 10 + digit;
    }
    return negative ? to_signed(~magnitude + 1) : to_signed(magnitude);
  }

  uint64_t parse_memo_index(const std::string& text) const {
    const int64_t index = parse_decimal(text);
    if (index < 0) fail(op() + " has a negative memo index");
    return static_cast<uint64_t>(index);
  }

  // -- stack; a MARK fences off the items below it, as in Python's unpickler
  std::size_t fence() const { return marks_.empty() ? 0 : marks_.back(); }
  void require(std::size_t n) const {
    const std::size_t available = stack_.size() - fence();
    if (available < n) {
      fail("stack underflow: " + op() + " needs " + std::to_string(n) + " item(s), found " +
           std::to_string(available) + (marks_.empty() ? "" : " above the MARK"));
    }
  }
  NodePtr pop() {
    require(1);
    NodePtr top = std::move(stack_.back());
    stack_.pop_back();
    return top;
  }
  std::vector<NodePtr> pop_to_mark() {
    if (marks_.empty()) fail(op() + " without a preceding MARK");
    const auto begin = stack_.begin() + static_cast<std::ptrdiff_t>(marks_.back());
    std::vector<NodePtr> items(std::make_move_iterator(begin),
                               std::make_move_iterator(stack_.end()));
    stack_.erase(begin, stack_.end());
    marks_.pop_back();
    return items;
  }
  void push(NodePtr node) { stack_.push_back(std::move(node)); }

  // -- memo
  void memo_put(uint64_t index) {
    require(1);
    memo_[index] = stack_.back();
  }
  void memo_get(uint64_t index) {
    const auto it = memo_.find(index);
    if (it == memo_.end()) {
      fail("memo miss: " + op() + " of index " + std::to_string(index) + " that was never stored");
    }
    push(it->second);
  }

  // -- values
  void push_int(int64_t value) {
    auto node = make(NodeKind::kInt);
    node->integer = value;
    push(std::move(node));
  }
  void push_text(NodeKind kind, std::string text) {
    auto node = make(kind);
    node->text = std::move(text);
    push(std::move(node));
  }
  void push_sequence(NodeKind kind, std::vector<NodePtr> items) {
    auto node = make(kind);
    node->items = std::move(items);
    push(std::move(node));
  }
  int64_t decode_long(const std::string& bytes) const;
  void set_item(Node& dict, NodePtr key, NodePtr value) const;
  Node& target(NodeKind kind, const char* what) const;

  // -- numpy
  void load_global(const std::string& module, const std::string& name);
  void reduce();
  void build();
  void build_dtype(Node& dtype, const Node& state);
  void build_array(Node& array, const Node& state);
  std::vector<int64_t> shape_from(const Node& node) const;
  const std::string& payload(const Node& node, const char* what) const;
  void check_payload_size(const NdArray& array) const;

  // -- opcodes: run() calls each one's handler from kOpcodes, STOP's (the value) itself
  using OpHandler = void (Unpickler::*)();
  struct OpcodeEntry {
    unsigned char code;
    OpHandler handler;
  };
  static const OpcodeEntry kOpcodes[];
  static OpHandler op_handler(unsigned char code);
  Value op_stop();
  [[noreturn]] void op_refused() const;
  // framing and control
  void op_proto();
  void op_frame();
  void op_mark() { marks_.push_back(stack_.size()); }
  void op_pop();
  void op_pop_mark() { pop_to_mark(); }
  void op_dup() {
    require(1);
    push(stack_.back());
  }
  // memo
  void op_put() { memo_put(parse_memo_index(read_line())); }
  template <std::size_t kWidth>
  void op_binput() {
    memo_put(read_uint(kWidth));
  }
  void op_memoize() { memo_put(memo_.size()); }
  void op_get() { memo_get(parse_memo_index(read_line())); }
  template <std::size_t kWidth>
  void op_binget() {
    memo_get(read_uint(kWidth));
  }
  // scalars
  void op_none() { push(none_); }
  template <bool kValue>
  void op_bool() {
    push(kValue ? true_ : false_);
  }
  void op_int();
  void op_binint() { push_int(load_le_signed(take(4), 4)); }
  template <std::size_t kWidth>
  void op_binint_unsigned() {
    push_int(static_cast<int64_t>(read_uint(kWidth)));
  }
  void op_long1() { push_int(decode_long(read_string(read_uint(1)))); }
  void op_long4();
  void op_binfloat();
  // text and bytes: a length of kWidth bytes, then the text
  template <NodeKind kKind, std::size_t kWidth>
  void op_text() {
    push_text(kKind, read_string(read_uint(kWidth)));
  }
  void op_binstring();
  // containers
  void op_empty_dict();
  template <NodeKind kKind>
  void op_empty_sequence() {
    push_sequence(kKind, {});
  }
  template <NodeKind kKind>
  void op_mark_sequence() {
    push_sequence(kKind, pop_to_mark());
  }
  void op_tuple_n();
  void op_append();
  void op_appends();
  void op_setitem();
  void op_setitems();
  void op_dict();
  // numpy reconstruction (REDUCE and BUILD are reduce() and build())
  void op_global();
  void op_stack_global();

  // -- conversion to Value
  Value convert(Node& node, int depth);

  const std::string& in_;
  const std::string& source_;
  std::size_t pos_ = 0;
  std::size_t op_offset_ = 0;
  unsigned char op_code_ = 0;
  std::vector<NodePtr> stack_;
  std::vector<std::size_t> marks_;
  std::unordered_map<uint64_t, NodePtr> memo_;
  std::vector<NodePtr> all_nodes_;
  NodePtr none_, true_, false_;
  // Shared references can make a tiny pickle expand exponentially when copied into a Value
  // tree; these budgets keep the copy linear in the input size.
  uint64_t values_left_ = 0;
  uint64_t bytes_left_ = 0;
};

int64_t Unpickler::decode_long(const std::string& bytes) const {
  const std::size_t n = bytes.size();
  if (n == 0) return 0;
  if (n <= 8) return load_le_signed(bytes.data(), n);
  // Longer encodings fit only when the extra bytes are pure sign extension.
  const char extension = (static_cast<unsigned char>(bytes[n - 1]) & 0x80) ? '\xff' : '\0';
  const bool top_bit = (static_cast<unsigned char>(bytes[7]) & 0x80) != 0;
  bool fits = top_bit == (extension != '\0');
  for (std::size_t i = 8; i < n && fits; ++i) fits = bytes[i] == extension;
  if (!fits) fail(op() + " integer does not fit in 64 bits");
  return load_le_signed(bytes.data(), 8);
}

Node& Unpickler::target(NodeKind kind, const char* what) const {
  Node& node = *stack_.back();
  if (node.kind != kind) {
    fail(op() + " expects a " + what + " below its arguments, found " + node_kind_name(node));
  }
  return node;
}

void Unpickler::set_item(Node& dict, NodePtr key, NodePtr value) const {
  if (!dict.index) dict.index = std::make_unique<DictIndex>();
  std::size_t* slot = nullptr;
  std::size_t fresh = dict.entries.size();
  if (key->kind == NodeKind::kString) {
    slot = &dict.index->by_string.emplace(key->text, fresh).first->second;
  } else if (key->kind == NodeKind::kInt) {
    slot = &dict.index->by_int.emplace(key->integer, fresh).first->second;
  } else {
    fail(std::string("unsupported dict key of type ") + node_kind_name(*key),
         "only str and int keys are allowed");
  }
  if (*slot == fresh) {
    dict.entries.emplace_back(std::move(key), std::move(value));
  } else {
    dict.entries[*slot].second = std::move(value);  // Python keeps the first key and position
  }
}

void Unpickler::load_global(const std::string& module, const std::string& name) {
  for (const auto& allowed : kAllowedGlobals) {
    if (module == allowed.module && name == allowed.name) {
      auto node = make(NodeKind::kGlobal);
      node->global = allowed.kind;
      node->text = module + "." + name;
      push(std::move(node));
      return;
    }
  }
  fail("refusing pickle global " + detail::quoted(module + "." + name),
       "only numpy array globals are allowed");
}

const std::string& Unpickler::payload(const Node& node, const char* what) const {
  // A Python 2 str (BINSTRING) is 8-bit data, which numpy accepts as array bytes.
  if (node.kind != NodeKind::kBytes && node.kind != NodeKind::kString) {
    fail(std::string(what) + " must be bytes, found " + node_kind_name(node),
         "object arrays are not supported");
  }
  return node.text;
}

void Unpickler::check_payload_size(const NdArray& array) const {
  int64_t bytes = static_cast<int64_t>(dtype_itemsize(array.dtype));
  for (const int64_t dim : array.shape) {
    if (!checked_mul(bytes, dim, &bytes)) {
      fail("array shape " + shape_text(array.shape) + " is too large");
    }
  }
  if (static_cast<uint64_t>(bytes) != array.data.size()) {
    fail("array data has " + std::to_string(array.data.size()) + " bytes but a " +
         dtype_name(array.dtype) + " array of shape " + shape_text(array.shape) + " needs " +
         std::to_string(bytes));
  }
}

void Unpickler::reduce() {
  require(2);
  NodePtr args = pop();
  NodePtr callable = pop();
  if (callable->kind != NodeKind::kGlobal) {
    fail(std::string("REDUCE may only call a whitelisted numpy global, not a ") +
         node_kind_name(*callable));
  }
  if (args->kind != NodeKind::kTuple) {
    fail("REDUCE arguments for " + callable->text + " must be a tuple, found " +
         node_kind_name(*args));
  }
  const auto& a = args->items;
  const std::string call = callable->text + "()";
  switch (callable->global) {
    case NumpyGlobal::kReconstruct: {
      // numpy writes _reconstruct(numpy.ndarray, (0,), b'b'); BUILD then sets the contents.
      if (a.size() != 3 || a[0]->kind != NodeKind::kGlobal ||
          a[0]->global != NumpyGlobal::kNdArrayType || a[1]->kind != NodeKind::kTuple ||
          (a[2]->kind != NodeKind::kBytes && a[2]->kind != NodeKind::kString)) {
        fail(call + " expects (numpy.ndarray, shape tuple, dtype char)");
      }
      push(make(NodeKind::kPendingArray));
      return;
    }
    case NumpyGlobal::kDTypeType: {
      // numpy writes dtype('f8', False, True) (align, copy); BUILD then sets the byte order.
      if (a.size() != 3 || a[0]->kind != NodeKind::kString ||
          (a[1]->kind != NodeKind::kBool && a[1]->kind != NodeKind::kInt) ||
          (a[2]->kind != NodeKind::kBool && a[2]->kind != NodeKind::kInt)) {
        fail(call + " expects (code str, align bool, copy bool)");
      }
      auto node = make(NodeKind::kDType);
      node->text = a[0]->text;
      if (!dtype_from_code(node->text, &node->dtype)) {
        fail("unsupported numpy dtype " + detail::quoted(node->text),
             node->text.rfind("O", 0) == 0
                 ? "object arrays can hold arbitrary Python objects and are refused"
                 : "supported are b1 u1 i1 i2 i4 i8 f4 f8");
      }
      push(std::move(node));
      return;
    }
    case NumpyGlobal::kScalar: {
      // A numpy scalar: scalar(dtype, raw element bytes) becomes a 0-d array.
      if (a.size() != 2 || a[0]->kind != NodeKind::kDType) {
        fail(call + " expects (numpy dtype, bytes)");
      }
      if (!a[0]->flag) fail(call + " uses a dtype whose state was never set by BUILD");
      auto node = make(NodeKind::kArray);
      node->array = std::make_unique<NdArray>();
      node->array->dtype = a[0]->dtype;
      node->array->data = payload(*a[1], "numpy scalar data");
      check_payload_size(*node->array);
      push(std::move(node));
      return;
    }
    case NumpyGlobal::kNdArrayType:
      fail("REDUCE may not call numpy.ndarray directly",
           "only _reconstruct(numpy.ndarray, ...) is allowed");
  }
}

void Unpickler::build() {
  require(2);
  NodePtr state = pop();
  Node& object = *stack_.back();
  if (state->kind != NodeKind::kTuple) {
    fail(std::string("BUILD state must be a tuple, found ") + node_kind_name(*state));
  }
  if (object.kind == NodeKind::kDType && !object.flag) {
    build_dtype(object, *state);
  } else if (object.kind == NodeKind::kPendingArray) {
    build_array(object, *state);
  } else {
    fail(std::string("BUILD applies only to a new numpy array or dtype, not to a ") +
         (object.kind == NodeKind::kDType ? "dtype that was already built"
                                          : node_kind_name(object)));
  }
}

void Unpickler::build_dtype(Node& dtype, const Node& state) {
  // numpy's dtype state: (3, byteorder, subarray, names, fields, elsize, alignment, flags)
  // and version 4 appends metadata. Anything structured (names/fields/subarray) is refused.
  const auto& s = state.items;
  const bool shape_ok = (s.size() == 8 || s.size() == 9) && s[0]->kind == NodeKind::kInt &&
                        s[0]->integer == static_cast<int64_t>(s.size()) - 5 &&
                        s[1]->kind == NodeKind::kString;
  if (!shape_ok) {
    fail(
        "numpy dtype state must be (3, byteorder, subarray, names, fields, elsize, alignment, "
        "flags)");
  }
  if (s[2]->kind != NodeKind::kNone || s[3]->kind != NodeKind::kNone ||
      s[4]->kind != NodeKind::kNone) {
    fail("structured or subarray numpy dtype " + detail::quoted(dtype.text) + " is not supported");
  }
  const std::string& order = s[1]->text;
  if (dtype_itemsize(dtype.dtype) > 1) {
    if (order == ">") {
      fail("big-endian numpy dtype " + detail::quoted(">" + dtype.text) + " is not supported");
    }
    if (order != "<")
      fail("unsupported byte order " + detail::quoted(order) + " for " + dtype.text);
  } else if (order != "|" && order != "<" && order != ">" && order != "=") {
    fail("unsupported byte order " + detail::quoted(order) + " for " + dtype.text);
  }
  dtype.flag = true;
}

std::vector<int64_t> Unpickler::shape_from(const Node& node) const {
  if (node.kind != NodeKind::kTuple) {
    fail(std::string("numpy array shape must be a tuple, found ") + node_kind_name(node));
  }
  std::vector<int64_t> shape;
  for (const auto& dim : node.items) {
    if (dim->kind != NodeKind::kInt || dim->integer < 0) {
      fail("numpy array shape must hold non-negative ints");
    }
    shape.push_back(dim->integer);
  }
  return shape;
}

void Unpickler::build_array(Node& array, const Node& state) {
  // numpy's array state: (1, shape, dtype, is_fortran, data); very old numpy omits the 1.
  const auto& s = state.items;
  std::size_t first = 0;
  if (s.size() == 5 && s[0]->kind == NodeKind::kInt && s[0]->integer == 1) {
    first = 1;
  } else if (s.size() != 4) {
    fail("numpy array state must be (1, shape, dtype, is_fortran, data)");
  }
  const Node& dtype = *s[first + 1];
  const Node& fortran = *s[first + 2];
  if (dtype.kind != NodeKind::kDType) {
    fail(std::string("numpy array state needs a dtype, found ") + node_kind_name(dtype));
  }
  if (!dtype.flag) fail("numpy array uses a dtype whose state was never set by BUILD");
  const bool fortran_ok = fortran.kind == NodeKind::kBool ||
                          (fortran.kind == NodeKind::kInt && (fortran.integer & ~1) == 0);
  if (!fortran_ok) fail("numpy array is_fortran flag must be a bool");
  auto result = std::make_unique<NdArray>();
  result->dtype = dtype.dtype;
  result->shape = shape_from(*s[first]);
  result->fortran_order = fortran.kind == NodeKind::kBool ? fortran.flag : fortran.integer != 0;
  result->data = payload(*s[first + 3], "numpy array data");
  check_payload_size(*result);
  array.array = std::move(result);
  array.kind = NodeKind::kArray;
}

Value Unpickler::convert(Node& node, int depth) {
  if (values_left_ == 0) {
    fail_node(node,
              "pickle expands to too many values through shared references (possible "
              "memory bomb)");
  }
  --values_left_;
  auto spend_bytes = [&](std::size_t n) {
    if (n > bytes_left_) {
      fail_node(node,
                "pickle expands to too many bytes through shared references (possible "
                "memory bomb)");
    }
    bytes_left_ -= n;
  };
  switch (node.kind) {
    case NodeKind::kNone: return Value::none();
    case NodeKind::kBool: return Value::boolean(node.flag);
    case NodeKind::kInt: return Value::integer(node.integer);
    case NodeKind::kFloat: return Value::real(node.real);
    case NodeKind::kString: spend_bytes(node.text.size()); return Value::string(node.text);
    case NodeKind::kBytes: spend_bytes(node.text.size()); return Value::bytes(node.text);
    case NodeKind::kArray: spend_bytes(node.array->data.size()); return Value::array(*node.array);
    case NodeKind::kGlobal:
      fail_node(node, "the numpy global " + node.text + " cannot be a value by itself");
    case NodeKind::kDType: fail_node(node, "a bare numpy dtype object as a value is not supported");
    case NodeKind::kPendingArray:
      fail_node(node, "numpy array was never given its contents by BUILD");
    case NodeKind::kList:
    case NodeKind::kTuple:
    case NodeKind::kDict: break;
  }
  if (depth >= kMaxDepth) {
    fail_node(node, "containers nest deeper than " + std::to_string(kMaxDepth) + " levels");
  }
  if (node.visiting) {
    fail_node(node,
              std::string("recursive structure: a ") + node_kind_name(node) + " contains itself");
  }
  node.visiting = true;
  Value result;
  if (node.kind == NodeKind::kDict) {
    std::vector<DictEntry> entries;
    entries.reserve(node.entries.size());
    for (const auto& [key, value] : node.entries) {
      entries.push_back({convert(*key, depth + 1), convert(*value, depth + 1)});
    }
    result = Value::dict(std::move(entries));
  } else {
    std::vector<Value> items;
    items.reserve(node.items.size());
    for (const auto& item : node.items) items.push_back(convert(*item, depth + 1));
    result = node.kind == NodeKind::kList ? Value::list(std::move(items))
                                          : Value::tuple(std::move(items));
  }
  node.visiting = false;
  return result;
}

// The opcodes this reader runs, but STOP; any other is refused.
const Unpickler::OpcodeEntry Unpickler::kOpcodes[] = {
    // -- framing and control
    {0x80, &Unpickler::op_proto},
    {0x95, &Unpickler::op_frame},
    {'(', &Unpickler::op_mark},
    {'0', &Unpickler::op_pop},
    {'1', &Unpickler::op_pop_mark},
    {'2', &Unpickler::op_dup},
    // -- memo
    {'p', &Unpickler::op_put},
    {'q', &Unpickler::op_binput<1>},  // BINPUT
    {'r', &Unpickler::op_binput<4>},  // LONG_BINPUT
    {0x94, &Unpickler::op_memoize},
    {'g', &Unpickler::op_get},
    {'h', &Unpickler::op_binget<1>},  // BINGET
    {'j', &Unpickler::op_binget<4>},  // LONG_BINGET
    // -- scalars
    {'N', &Unpickler::op_none},
    {0x88, &Unpickler::op_bool<true>},   // NEWTRUE
    {0x89, &Unpickler::op_bool<false>},  // NEWFALSE
    {'I', &Unpickler::op_int},
    {'J', &Unpickler::op_binint},
    {'K', &Unpickler::op_binint_unsigned<1>},  // BININT1
    {'M', &Unpickler::op_binint_unsigned<2>},  // BININT2
    {0x8a, &Unpickler::op_long1},
    {0x8b, &Unpickler::op_long4},
    {'G', &Unpickler::op_binfloat},
    // -- text and bytes
    {'X', &Unpickler::op_text<NodeKind::kString, 4>},   // BINUNICODE
    {0x8c, &Unpickler::op_text<NodeKind::kString, 1>},  // SHORT_BINUNICODE
    {0x8d, &Unpickler::op_text<NodeKind::kString, 8>},  // BINUNICODE8
    {'T', &Unpickler::op_binstring},
    {'U', &Unpickler::op_text<NodeKind::kString, 1>},  // SHORT_BINSTRING
    {'B', &Unpickler::op_text<NodeKind::kBytes, 4>},   // BINBYTES
    {'C', &Unpickler::op_text<NodeKind::kBytes, 1>},   // SHORT_BINBYTES
    {0x8e, &Unpickler::op_text<NodeKind::kBytes, 8>},  // BINBYTES8
    // -- containers
    {'}', &Unpickler::op_empty_dict},
    {']', &Unpickler::op_empty_sequence<NodeKind::kList>},   // EMPTY_LIST
    {')', &Unpickler::op_empty_sequence<NodeKind::kTuple>},  // EMPTY_TUPLE
    {'t', &Unpickler::op_mark_sequence<NodeKind::kTuple>},   // TUPLE
    {'l', &Unpickler::op_mark_sequence<NodeKind::kList>},    // LIST
    {0x85, &Unpickler::op_tuple_n},
    {0x86, &Unpickler::op_tuple_n},
    {0x87, &Unpickler::op_tuple_n},
    {'a', &Unpickler::op_append},
    {'e', &Unpickler::op_appends},
    {'s', &Unpickler::op_setitem},
    {'u', &Unpickler::op_setitems},
    {'d', &Unpickler::op_dict},
    // -- numpy reconstruction
    {'c', &Unpickler::op_global},
    {0x93, &Unpickler::op_stack_global},
    {'R', &Unpickler::reduce},
    {'b', &Unpickler::build},
};

// The handler of `code` from kOpcodes; null for an opcode this reader refuses (and STOP).
Unpickler::OpHandler Unpickler::op_handler(unsigned char code) {
  static const std::array<OpHandler, 256> table = [] {
    std::array<OpHandler, 256> handlers{};
    for (const OpcodeEntry& entry : kOpcodes) handlers[entry.code] = entry.handler;
    return handlers;
  }();
  return table[code];
}

Value Unpickler::run() {
  while (true) {
    op_offset_ = pos_;
    if (pos_ >= in_.size()) fail("truncated pickle: input ended without a STOP opcode");
    op_code_ = static_cast<unsigned char>(in_[pos_++]);
    if (op_code_ == '.') return op_stop();
    const OpHandler handler = op_handler(op_code_);
    if (handler == nullptr) op_refused();
    (this->*handler)();
  }
}

// STOP: the one object on the stack, copied into a Value tree.
Value Unpickler::op_stop() {
  if (!marks_.empty()) fail("STOP with an unclosed MARK");
  if (stack_.size() != 1) {
    fail("STOP expects exactly one object on the stack, found " + std::to_string(stack_.size()));
  }
  values_left_ = 4 * uint64_t{in_.size()} + 4096;
  bytes_left_ = 4 * uint64_t{in_.size()} + (uint64_t{16} << 20);
  return convert(*stack_.back(), 0);
}

// An opcode without a handler: unknown, or known and refused.
void Unpickler::op_refused() const {
  std::ostringstream hex;
  hex << "0x" << std::hex << static_cast<int>(op_code_);
  const char* name = opcode_name(op_code_);
  if (name == nullptr) fail("unknown pickle opcode " + hex.str());
  fail(std::string("unsupported pickle opcode ") + name + " (" + hex.str() + ")",
       "only plain containers and numpy arrays are allowed");
}

// ---- The opcodes ----------------------------------------------------------------------------

// PROTO: the protocol version, at most 5.
void Unpickler::op_proto() {
  const auto version = read_uint(1);
  if (version > 5) {
    fail("unsupported pickle protocol " + std::to_string(version), "this reader handles 0-5");
  }
}

// FRAME: a buffering hint; only its length is checked.
void Unpickler::op_frame() {
  const uint64_t length = read_uint(8);
  if (length > remaining()) {
    fail("truncated pickle: FRAME announces " + std::to_string(length) + " bytes but only " +
         std::to_string(remaining()) + " remain");
  }
}

// POP: may also discard a bare MARK.
void Unpickler::op_pop() {
  if (stack_.size() > fence()) {
    stack_.pop_back();
  } else if (!marks_.empty()) {
    marks_.pop_back();
  } else {
    require(1);
  }
}

// INT: decimal text; protocol 0 spells bools as 01 / 00.
void Unpickler::op_int() {
  const std::string line = read_line();
  if (line == "01" || line == "00") {
    push(line == "01" ? true_ : false_);
  } else {
    push_int(parse_decimal(line));
  }
}

// LONG4: a two's complement integer of a signed 4-byte length.
void Unpickler::op_long4() {
  const int64_t length = load_le_signed(take(4), 4);
  if (length < 0) fail("LONG4 has a negative length");
  push_int(decode_long(read_string(static_cast<uint64_t>(length))));
}

// BINFLOAT: big-endian IEEE 754 double.
void Unpickler::op_binfloat() {
  const char* p = take(8);
  uint64_t bits = 0;
  for (int i = 0; i < 8; ++i) bits = (bits << 8) | static_cast<unsigned char>(p[i]);
  auto node = make(NodeKind::kFloat);
  node->real = bits_to_double(bits);
  push(std::move(node));
}

// BINSTRING: Python 2 str, signed 4-byte length.
void Unpickler::op_binstring() {
  const int64_t length = load_le_signed(take(4), 4);
  if (length < 0) fail("BINSTRING has a negative length");
  push_text(NodeKind::kString, read_string(static_cast<uint64_t>(length)));
}

// EMPTY_DICT.
void Unpickler::op_empty_dict() {
  auto node = make(NodeKind::kDict);
  push(std::move(node));
}

// TUPLE1..3.
void Unpickler::op_tuple_n() {
  const std::size_t n = op_code_ - 0x84u;
  require(n);
  std::vector<NodePtr> items(stack_.end() - static_cast<std::ptrdiff_t>(n), stack_.end());
  stack_.resize(stack_.size() - n);
  push_sequence(NodeKind::kTuple, std::move(items));
}

// APPEND: the top item onto the list below it.
void Unpickler::op_append() {
  require(2);
  NodePtr value = pop();
  target(NodeKind::kList, "list").items.push_back(std::move(value));
}

// APPENDS: the items above the MARK onto the list below it.
void Unpickler::op_appends() {
  std::vector<NodePtr> values = pop_to_mark();
  require(1);
  auto& items = target(NodeKind::kList, "list").items;
  items.insert(items.end(), std::make_move_iterator(values.begin()),
               std::make_move_iterator(values.end()));
}

// SETITEM: key and value into the dict below them.
void Unpickler::op_setitem() {
  require(3);
  NodePtr value = pop();
  NodePtr key = pop();
  set_item(target(NodeKind::kDict, "dict"), std::move(key), std::move(value));
}

// SETITEMS: the key/value pairs above the MARK into the dict below it.
void Unpickler::op_setitems() {
  std::vector<NodePtr> pairs = pop_to_mark();
  if (pairs.size() % 2 != 0) {
    fail("SETITEMS needs key/value pairs, found " + std::to_string(pairs.size()) + " items");
  }
  require(1);
  Node& dict = target(NodeKind::kDict, "dict");
  for (std::size_t i = 0; i < pairs.size(); i += 2) {
    set_item(dict, std::move(pairs[i]), std::move(pairs[i + 1]));
  }
}

// DICT: a dict of the key/value pairs above the MARK.
void Unpickler::op_dict() {
  std::vector<NodePtr> pairs = pop_to_mark();
  if (pairs.size() % 2 != 0) {
    fail("DICT needs key/value pairs, found " + std::to_string(pairs.size()) + " items");
  }
  auto node = make(NodeKind::kDict);
  for (std::size_t i = 0; i < pairs.size(); i += 2) {
    set_item(*node, std::move(pairs[i]), std::move(pairs[i + 1]));
  }
  push(std::move(node));
}

// GLOBAL "module\nname\n".
void Unpickler::op_global() {
  const std::string module = read_line();
  const std::string name = read_line();
  load_global(module, name);
}

// STACK_GLOBAL: module and name from the stack.
void Unpickler::op_stack_global() {
  require(2);
  NodePtr name = pop();
  NodePtr module = pop();
  if (module->kind != NodeKind::kString || name->kind != NodeKind::kString) {
    fail("STACK_GLOBAL needs two str items (module, name)");
  }
  load_global(module->text, name->text);
}

}  // namespace

// ---- Entry points ---------------------------------------------------------------------------

Value read_pickle_bytes(const std::string& bytes, const std::string& source_name) {
  Unpickler unpickler(bytes, source_name);
  return unpickler.run();
}

Value read_pickle_file(const std::string& path) {
  std::ifstream file(path, std::ios::binary);
  if (!file) {
    throw Error("cannot open pickle file " + path + ": " + std::strerror(errno));
  }
  std::string bytes;
  char buffer[1 << 16];
  while (file.read(buffer, sizeof buffer) || file.gcount() > 0) {
    bytes.append(buffer, static_cast<std::size_t>(file.gcount()));
  }
  if (file.bad()) throw Error("cannot read pickle file " + path + ": " + std::strerror(errno));
  return read_pickle_bytes(bytes, path);
}

}  // namespace hcp::pickle
