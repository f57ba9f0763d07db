// Tests for the restricted pickle reader: real D3IL files (when ../shared is present), the
// fixtures in test/data/pickle (written by make_fixtures.py), and hand-made opcode streams for
// every refusal path. HCP_SOURCE_DIR (the repository root) must be defined by the build.
#include <catch2/catch.hpp>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "hcp/core/error.h"
#include "hcp/data/pickle_reader.h"
#include "test/support/skip.h"
#include "test/support/temp_dir.h"

#ifndef HCP_SOURCE_DIR
#define HCP_SOURCE_DIR "."
#endif

namespace {

using hcp::pickle::DType;
using hcp::pickle::NdArray;
using hcp::pickle::read_pickle_bytes;
using hcp::pickle::read_pickle_file;
using hcp::pickle::Value;

const std::string kFixtures = std::string(HCP_SOURCE_DIR) + "/test/data/pickle/";

std::string slurp(const std::string& path) {
  std::ifstream file(path, std::ios::binary);
  REQUIRE(file.good());
  std::ostringstream out;
  out << file.rdbuf();
  return out.str();
}

std::string d3il_sample_dir() {
  const auto shared = hcp::test::shared_dir();
  return shared.empty() ? std::string() : (shared / "data" / "d3il_avoiding_sample").string();
}

// Opcode bytes written as numbers, so that hex escapes never swallow the next character.
std::string ops(std::initializer_list<int> codes) {
  std::string out;
  for (const int code : codes) out += static_cast<char>(code);
  return out;
}

// The message of the hcp::Error that decoding `bytes` must throw.
std::string refusal(const std::string& bytes, const std::string& name = "test.pkl") {
  try {
    read_pickle_bytes(bytes, name);
  } catch (const hcp::Error& error) {
    const std::string message = error.what();
    CHECK(message.find('\n') == std::string::npos);  // one line for the user
    CHECK(message.rfind(name + ": ", 0) == 0);       // names the source first
    return message;
  }
  FAIL("expected hcp::Error for " << name);
  return "";
}

std::string file_refusal(const std::string& fixture) {
  try {
    read_pickle_file(kFixtures + fixture);
  } catch (const hcp::Error& error) {
    const std::string message = error.what();
    CHECK(message.find('\n') == std::string::npos);
    CHECK(message.find(fixture) != std::string::npos);
    return message;
  }
  FAIL("expected hcp::Error for " << fixture);
  return "";
}

bool contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

std::vector<std::string> keys_of(const Value& dict) {
  std::vector<std::string> keys;
  for (const auto& entry : dict.entries()) keys.push_back(entry.key.as_string());
  return keys;
}

}  // namespace

TEST_CASE("pickle: the real D3IL demonstrations decode to the expected arrays",
          "[pickle][shared]") {
  const std::string dir = d3il_sample_dir();
  if (!std::filesystem::is_directory(dir)) {
    HCP_SKIP_UNLESS_CI("../shared/data/d3il_avoiding_sample not found");
  }
  const auto expected = nlohmann::json::parse(slurp(dir + "/expected.json"));
  int checked = 0;
  for (const auto& [name, want] : expected.items()) {
    INFO(name);
    const Value root = read_pickle_file(dir + "/" + name);
    REQUIRE(keys_of(root) == std::vector<std::string>{"robot"});
    const Value& robot = root.at("robot");
    const auto steps = want.at("steps").get<int64_t>();
    const NdArray& des = robot.at("des_c_pos").as_array();
    const NdArray& pos = robot.at("c_pos").as_array();
    for (const NdArray* array : {&des, &pos}) {
      CHECK(array->dtype == DType::kFloat64);
      CHECK(array->shape == std::vector<int64_t>{steps, 3});
      CHECK(array->rows() == steps);
      CHECK_FALSE(array->fortran_order);
    }
    CHECK(robot.at("j_pos").as_array().shape == std::vector<int64_t>{steps, 7});
    CHECK(robot.at("sim_step").as_array().dtype == DType::kInt64);

    // The dataset's observation is [des_c_pos[:2], c_pos[:2]] per row.
    const std::vector<double> d = des.to_double();
    const std::vector<double> c = pos.to_double();
    const auto first = want.at("obs_first").get<std::vector<double>>();
    const auto last = want.at("obs_last").get<std::vector<double>>();
    const std::size_t end = 3 * static_cast<std::size_t>(steps - 1);
    const std::vector<double> got_first{d[0], d[1], c[0], c[1]};
    const std::vector<double> got_last{d[end], d[end + 1], c[end], c[end + 1]};
    double sum = 0.0;
    for (int64_t row = 0; row < steps; ++row) {
      sum += d[3 * row] + d[3 * row + 1] + c[3 * row] + c[3 * row + 1];
    }
    for (std::size_t i = 0; i < 4; ++i) {
      CHECK(std::abs(got_first[i] - first[i]) < 1e-12);
      CHECK(std::abs(got_last[i] - last[i]) < 1e-12);
    }
    CHECK(std::abs(sum - want.at("obs_sum").get<double>()) < 1e-9);

    // Steps are strictly increasing ints, which only holds if int64 decoding is right.
    const std::vector<int64_t> sim_step = robot.at("sim_step").as_array().to_int64();
    REQUIRE(static_cast<int64_t>(sim_step.size()) == steps);
    for (std::size_t i = 1; i < sim_step.size(); ++i) CHECK(sim_step[i] > sim_step[i - 1]);
    ++checked;
  }
  CHECK(checked == 8);

  // Cutting a real file anywhere must give a clean error (sampled: every 61st length).
  const std::string bytes = slurp(dir + "/env_017_00.pkl");
  for (std::size_t length = 0; length < bytes.size(); length += 61) {
    CHECK(contains(refusal(bytes.substr(0, length), "env_017_00.pkl"), "truncated"));
  }
}

TEST_CASE("pickle: plain containers decode to exact values (protocols 2, 3, 4)", "[pickle]") {
  for (const std::string name : {"containers_p2.pkl", "containers_p3.pkl", "containers_p4.pkl"}) {
    INFO(name);
    const Value v = read_pickle_file(kFixtures + name);
    REQUIRE(v.is_dict());
    CHECK(v.entries().front().key.as_string() == "none");  // insertion order is kept
    CHECK(v.at("none").is_none());
    CHECK(v.at("true").as_bool());
    CHECK_FALSE(v.at("false").as_bool());
    CHECK(v.at("small").as_int() == 7);
    CHECK(v.at("int2").as_int() == 300);
    CHECK(v.at("neg").as_int() == -3);
    CHECK(v.at("int4").as_int() == -70000);
    CHECK(v.at("big").as_int() == (int64_t{1} << 40));
    CHECK(v.at("neg_big").as_int() == -(int64_t{1} << 40) - 5);
    CHECK(v.at("max").as_int() == INT64_MAX);
    CHECK(v.at("min").as_int() == INT64_MIN);
    CHECK(v.at("float").as_double() == 1.5);
    CHECK(v.at("neg_float").as_double() == -0.1);
    CHECK(v.at("str").as_string() == "h\xc3\xa9llo");
    CHECK(v.at("empty_str").as_string().empty());
    CHECK(v.at("long_str").as_string() == std::string(256, 'x'));

    const Value& list = v.at("list");
    REQUIRE(list.kind() == Value::Kind::kList);
    REQUIRE(list.size() == 4);
    CHECK(list.item(0).as_int() == 1);
    CHECK(list.item(1).as_string() == "two");
    CHECK(list.item(2).kind() == Value::Kind::kFloat);
    CHECK(list.item(2).as_double() == 3.0);
    CHECK(list.item(3).item(0).as_int() == 4);

    CHECK(v.at("tuple1").kind() == Value::Kind::kTuple);
    CHECK(v.at("tuple1").size() == 1);
    CHECK(v.at("tuple2").item(1).as_int() == 2);
    const Value& t3 = v.at("tuple3");
    CHECK((t3.item(0).as_string() == "a" && t3.item(1).is_none() && !t3.item(2).as_bool()));
    REQUIRE(v.at("tuple5").size() == 5);
    CHECK(v.at("tuple5").item(4).as_int() == 5);
    CHECK(v.at("empty_tuple").kind() == Value::Kind::kTuple);
    CHECK(v.at("empty_tuple").size() == 0);
    CHECK(v.at("empty_list").kind() == Value::Kind::kList);
    CHECK(v.at("nested").at("a").at("b").size() == 0);

    const Value& int_keys = v.at("int_keys");
    CHECK(int_keys.at_int(5).as_string() == "five");
    CHECK(int_keys.at_int(-1).as_string() == "minus one");
    CHECK(int_keys.entries().front().key.as_int() == 5);

    // The same list object appears twice (memo): both copies hold its contents.
    const Value& shared = v.at("shared");
    REQUIRE(shared.size() == 2);
    for (const Value& copy : shared.items()) {
      REQUIRE(copy.size() == 2);
      CHECK(copy.item(0).as_int() == 1);
      CHECK(copy.item(1).as_int() == 2);
    }
    if (v.contains("bytes")) CHECK(v.at("bytes").as_bytes() == std::string("\x00\x01\xff", 3));
  }
  CHECK_FALSE(read_pickle_file(kFixtures + "containers_p2.pkl").contains("bytes"));
  CHECK(read_pickle_file(kFixtures + "containers_p4.pkl").contains("bytes"));
}

TEST_CASE("pickle: numpy-style arrays and scalars decode exactly", "[pickle]") {
  for (const std::string name : {"arrays_p4.pkl", "arrays_p3.pkl"}) {
    INFO(name);
    const Value v = read_pickle_file(kFixtures + name);

    const NdArray& f32 = v.at("f32").as_array();
    CHECK(f32.dtype == DType::kFloat32);
    CHECK(f32.shape == std::vector<int64_t>{2, 3});
    CHECK(f32.rows() == 2);
    CHECK(f32.to_double() == std::vector<double>{0.5, -1.25, 2.0, 3.5, 4.0, -8.0});

    const NdArray& i64 = v.at("i64").as_array();
    CHECK(i64.dtype == DType::kInt64);
    CHECK(i64.to_int64() == std::vector<int64_t>{-1, 0, int64_t{1} << 40, -(int64_t{1} << 62)});
    CHECK(v.at("i32").as_array().dtype == DType::kInt32);
    CHECK(v.at("i32").as_array().to_int64() == std::vector<int64_t>{7, -7, INT32_MAX});

    const std::vector<double> one_to_six{1, 2, 3, 4, 5, 6};
    CHECK(v.at("f64").as_array().to_double() == one_to_six);
    CHECK_FALSE(v.at("f64").as_array().fortran_order);
    // Stored column by column; to_double() must still return row-major order.
    CHECK(v.at("f64_fortran").as_array().fortran_order);
    CHECK(v.at("f64_fortran").as_array().to_double() == one_to_six);

    CHECK(v.at("b1").as_array().dtype == DType::kBool);
    CHECK(v.at("b1").as_array().to_int64() == std::vector<int64_t>{1, 0, 1});
    CHECK(v.at("u1").as_array().dtype == DType::kUInt8);
    CHECK(v.at("u1").as_array().to_int64() == std::vector<int64_t>{0, 127, 128, 255});

    const NdArray& empty = v.at("empty").as_array();
    CHECK(empty.shape == std::vector<int64_t>{0, 3});
    CHECK(empty.rows() == 0);
    CHECK(empty.to_double().empty());

    // numpy scalars become 0-d arrays that read like numbers.
    const Value& scalar = v.at("scalar");
    REQUIRE(scalar.is_array());
    CHECK(scalar.as_array().shape.empty());
    CHECK(scalar.as_array().numel() == 1);
    CHECK(scalar.as_double() == 2.5);
    CHECK_THROWS_AS(scalar.as_array().rows(), hcp::Error);
    CHECK(v.at("int_scalar").as_int() == -42);
    CHECK(v.at("int_scalar").as_double() == -42.0);
    CHECK_THROWS_AS(v.at("f32").as_array().to_int64(), hcp::Error);
  }

  const Value numpy2 = read_pickle_file(kFixtures + "numpy2_p4.pkl");
  CHECK(numpy2.at("x").as_array().to_double() == std::vector<double>{1, 2, 3, 4, 5, 6});
  CHECK(numpy2.at("scalar").as_int() == -42);

  // Python 2 + numpy 1: GLOBAL opcodes, raw bytes as a Python 2 str, int align/copy flags.
  const Value py2 = read_pickle_file(kFixtures + "py2_p2.pkl");
  CHECK(py2.at("a").as_array().to_double() == std::vector<double>{0.25, -4.0});
}

TEST_CASE("pickle: to_double maps Fortran order to C order for any rank", "[pickle]") {
  NdArray array;
  array.dtype = DType::kInt16;
  array.shape = {2, 3, 4};
  array.fortran_order = true;
  array.data.assign(2 * 3 * 4 * 2, '\0');
  // Element (i, j, k) = 100i + 10j + k sits at Fortran offset i + 2j + 6k.
  for (int i = 0; i < 2; ++i) {
    for (int j = 0; j < 3; ++j) {
      for (int k = 0; k < 4; ++k) {
        const int value = 100 * i + 10 * j + k;
        const std::size_t at = 2 * static_cast<std::size_t>(i + 2 * j + 6 * k);
        array.data[at] = static_cast<char>(value & 0xff);
        array.data[at + 1] = static_cast<char>(value >> 8);
      }
    }
  }
  std::vector<double> expected;
  for (int i = 0; i < 2; ++i) {
    for (int j = 0; j < 3; ++j) {
      for (int k = 0; k < 4; ++k) expected.push_back(100 * i + 10 * j + k);
    }
  }
  CHECK(array.to_double() == expected);
  array.data.pop_back();  // a hand-built array with the wrong size is refused, not overread
  CHECK_THROWS_AS(array.to_double(), hcp::Error);
}

TEST_CASE("pickle: globals outside the numpy whitelist are refused", "[pickle]") {
  std::string m = file_refusal("forbidden_global.pkl");
  CHECK(contains(m, "refusing pickle global 'os.system' at byte 2"));
  CHECK(contains(m, "only numpy array globals are allowed"));

  m = file_refusal("forbidden_stack_global.pkl");
  CHECK(contains(m, "refusing pickle global 'os.system' at byte 16"));

  CHECK(contains(file_refusal("ordered_dict.pkl"), "'collections.OrderedDict' at byte 39"));
  // Python 3 writes bytes at protocol 2 through _codecs.encode; it stays refused.
  CHECK(contains(file_refusal("bytes_p2.pkl"), "'_codecs.encode'"));

  m = refusal(ops({0x80, 2}) + "cbuiltins\neval\n" + ops({'N', 0x85, 'R', '.'}));
  CHECK(contains(m, "'builtins.eval'"));
  // A near miss of a whitelisted name is still refused.
  CHECK(contains(refusal("cnumpy\nndarrays\n."), "'numpy.ndarrays'"));
  // Names with control characters are escaped so the message stays on one line.
  m = refusal(ops({0x8c, 4}) + "os\nx" + ops({0x8c, 1}) + "y" + ops({0x93, '.'}));
  CHECK(contains(m, "'os\\x0ax.y'"));

  // Whitelisted globals used in any other way than numpy does are refused too.
  const std::string ndarray = "cnumpy\nndarray\n";
  CHECK(contains(refusal(ndarray + ops({')', 'R', '.'})), "may not call numpy.ndarray"));
  CHECK(contains(refusal("cnumpy\ndtype\n" + ops({0x8c, 2}) + "f8" + ops({0x85, 'R', '.'})),
                 "expects (code str"));
  CHECK(contains(refusal(ndarray + "."), "cannot be a value"));
  CHECK(contains(refusal(ops({'N', ')', 'R', '.'})), "REDUCE may only call"));
  CHECK(contains(refusal(ops({']', ')', 'b', '.'})), "BUILD applies only"));
}

TEST_CASE("pickle: unsupported numpy arrays are refused", "[pickle]") {
  CHECK(contains(file_refusal("big_endian.pkl"), "big-endian numpy dtype '>f8'"));
  CHECK(contains(file_refusal("object_array.pkl"), "unsupported numpy dtype 'O8'"));
  CHECK(contains(file_refusal("bad_length.pkl"),
                 "array data has 40 bytes but a float64 array of shape (2, 3) needs 48"));
}

TEST_CASE("pickle: truncated input is refused at every length", "[pickle]") {
  CHECK(contains(file_refusal("truncated.pkl"), "truncated pickle"));
  // Without FRAME (protocol 3) the cut is found inside the array's data itself.
  const std::string p3 = slurp(kFixtures + "arrays_p3.pkl");
  const std::size_t data_at = p3.find(std::string("\x00\x00\x00\x3f", 4));  // 0.5f
  REQUIRE(data_at != std::string::npos);
  CHECK(contains(refusal(p3.substr(0, data_at + 5), "arrays_p3.pkl"),
                 "truncated pickle: SHORT_BINBYTES needs 24 more bytes but only 5 remain"));
  CHECK(contains(refusal(""), "truncated pickle: input ended without a STOP opcode at byte 0"));
  int prefixes = 0;
  for (const std::string name : {"containers_p2.pkl", "containers_p3.pkl", "containers_p4.pkl",
                                 "arrays_p3.pkl", "arrays_p4.pkl", "numpy2_p4.pkl", "py2_p2.pkl"}) {
    const std::string bytes = slurp(kFixtures + name);
    REQUIRE_NOTHROW(read_pickle_bytes(bytes, name));
    for (std::size_t length = 0; length < bytes.size(); ++length) {
      CHECK_THROWS_AS(read_pickle_bytes(bytes.substr(0, length), name), hcp::Error);
      ++prefixes;
    }
  }
  CHECK(prefixes > 4000);
}

TEST_CASE("pickle: unknown and unsupported opcodes are refused", "[pickle]") {
  CHECK(contains(refusal(ops({0x80, 4, 0xff, '.'})), "unknown pickle opcode 0xff at byte 2"));
  CHECK(contains(refusal(ops({0x80, 4, 0x8f, '.'})), "unsupported pickle opcode EMPTY_SET (0x8f)"));
  CHECK(contains(refusal(ops({'N', ')', 0x81, '.'})), "NEWOBJ"));
  CHECK(contains(refusal("S'text'\n."), "STRING"));
  CHECK(contains(refusal(ops({'P'}) + "id\n."), "PERSID"));
  CHECK(contains(refusal(ops({0x80, 6, 'N', '.'})), "unsupported pickle protocol 6"));
  // Protocol 5 is accepted as long as only supported opcodes follow.
  CHECK(read_pickle_bytes(ops({0x80, 5, 'K', 9, '.'}), "p5").as_int() == 9);
}

TEST_CASE("pickle: malformed streams give one-line errors", "[pickle]") {
  CHECK(contains(refusal("a."), "stack underflow: APPEND needs 2 item(s), found 0"));
  CHECK(contains(refusal("]N(a."), "found 0 above the MARK"));
  CHECK(contains(refusal(ops({'h', 5, '.'})), "memo miss: BINGET of index 5"));
  CHECK(contains(refusal("g7\n."), "memo miss: GET of index 7"));
  CHECK(contains(refusal("Nt."), "TUPLE without a preceding MARK"));
  CHECK(contains(refusal("NN."), "exactly one object on the stack, found 2"));
  CHECK(contains(refusal("(N."), "unclosed MARK"));
  CHECK(contains(refusal("."), "exactly one object on the stack, found 0"));
  CHECK(contains(refusal(ops({'X', 0xff, 0xff, 0xff, 0x7f}) + "abc."),
                 "truncated pickle: BINUNICODE needs 2147483647 more bytes but only 4 remain"));
  CHECK(contains(refusal(ops({0x8e, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, '.'})),
                 "truncated pickle: BINBYTES8"));
  CHECK(contains(refusal(ops({0x95, 100, 0, 0, 0, 0, 0, 0, 0, 'N', '.'})), "FRAME announces"));
  CHECK(contains(refusal(ops({0x8b, 0xff, 0xff, 0xff, 0xff, '.'})), "negative length"));
  CHECK(contains(refusal(ops({'T', 0xfe, 0xff, 0xff, 0xff, '.'})), "negative length"));
  // 2^64 needs 9 bytes and does not fit; 9 bytes of pure sign extension do.
  CHECK(contains(refusal(ops({0x8a, 9, 0, 0, 0, 0, 0, 0, 0, 0, 1, '.'})), "does not fit"));
  CHECK(contains(refusal(ops({0x8a, 9, 0, 0, 0, 0, 0, 0, 0, 0x80, 0, '.'})), "does not fit"));
  CHECK(
      read_pickle_bytes(ops({0x8a, 9, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0x7f, 0, '.'}), "t")
          .as_int() == INT64_MAX);
  CHECK(read_pickle_bytes(ops({0x8a, 10, 0, 0, 0, 0, 0, 0, 0, 0x80, 0xff, 0xff, '.'}), "t")
            .as_int() == INT64_MIN);
  CHECK(read_pickle_bytes(ops({0x8a, 0, '.'}), "t").as_int() == 0);
  CHECK(read_pickle_bytes(ops({0x8b, 2, 0, 0, 0, 0x00, 0x80, '.'}), "t").as_int() == -32768);
  CHECK(contains(refusal("Ix\n."), "malformed decimal"));
  CHECK(contains(refusal("I9223372036854775808\n."), "does not fit in 64 bits"));
  CHECK(contains(refusal("I12"), "no newline"));
  CHECK(contains(refusal(ops({'}', 'N', 0x88, 's', '.'})), "unsupported dict key of type None"));
  CHECK(contains(refusal(ops({']', 'N', 'N', 's', '.'})), "SETITEM expects a dict"));
  CHECK(contains(refusal(ops({'}', '(', 'N', 'u', '.'})), "key/value pairs"));

  // Structures that contain themselves, nest too deep or explode through shared references.
  CHECK(contains(refusal(ops({']', 0x94, 'h', 0, 'a', '.'})), "recursive structure"));
  std::string deep(2000, ']');
  deep += std::string(1999, 'a') + ".";
  CHECK(contains(refusal(deep), "nest deeper than 1000 levels"));
  std::string bomb = "N";
  for (int level = 0; level < 40; ++level) bomb += ops({'2', 0x86});  // t = (t, t)
  CHECK(contains(refusal(bomb + "."), "possible memory bomb"));
}

TEST_CASE("pickle: text-protocol and less common opcodes follow Python semantics", "[pickle]") {
  CHECK(read_pickle_bytes("I42\n.", "t").as_int() == 42);
  CHECK(read_pickle_bytes("I-9223372036854775808\n.", "t").as_int() == INT64_MIN);
  CHECK(read_pickle_bytes("I01\n.", "t").as_bool());
  CHECK_FALSE(read_pickle_bytes("I00\n.", "t").as_bool());
  CHECK(read_pickle_bytes(ops({'M', 0x34, 0x12, '.'}), "t").as_int() == 0x1234);
  CHECK(read_pickle_bytes(ops({'J', 0xfe, 0xff, 0xff, 0xff, '.'}), "t").as_int() == -2);
  CHECK(read_pickle_bytes(ops({'G', 0x3f, 0xf8, 0, 0, 0, 0, 0, 0, '.'}), "t").as_double() == 1.5);
  CHECK(read_pickle_bytes(ops({0x8d, 2, 0, 0, 0, 0, 0, 0, 0}) + "hi.", "t").as_string() == "hi");
  CHECK(read_pickle_bytes(ops({0x8e, 1, 0, 0, 0, 0, 0, 0, 0, 0, '.'}), "t").as_bytes() ==
        std::string(1, '\0'));
  CHECK(read_pickle_bytes(ops({'U', 2}) + "py.", "t").as_string() == "py");
  // POP, POP_MARK (and POP of a bare MARK), DUP, text and 4-byte memo.
  CHECK(read_pickle_bytes("(NN1N.", "t").is_none());
  CHECK(read_pickle_bytes("N(0.", "t").is_none());
  CHECK(read_pickle_bytes(ops({'K', 1, 'N', '0', '.'}), "t").as_int() == 1);
  const Value dup = read_pickle_bytes(ops({'K', 1, 'K', 2, '2', 0x87, '.'}), "t");
  CHECK((dup.size() == 3 && dup.item(2).as_int() == 2));
  CHECK(read_pickle_bytes("]p3\n0g3\n.", "t").kind() == Value::Kind::kList);
  CHECK(
      read_pickle_bytes(ops({'K', 8, 'r', 0, 0, 1, 0, '0', 'j', 0, 0, 1, 0, '.'}), "t").as_int() ==
      8);
  // LIST, APPENDS, DICT; a repeated key replaces the value but keeps its first position.
  const Value list = read_pickle_bytes(ops({'(', 'K', 1, 'l', '(', 'K', 2, 'K', 3, 'e', '.'}), "t");
  REQUIRE(list.size() == 3);
  CHECK(list.item(2).as_int() == 3);
  const std::string a = ops({0x8c, 1}) + "a";
  const std::string b = ops({0x8c, 1}) + "b";
  const Value dict = read_pickle_bytes(
      "(" + a + ops({'K', 1}) + b + ops({'K', 2}) + a + ops({'K', 3, 'd', '.'}), "t");
  REQUIRE(dict.size() == 2);
  CHECK(keys_of(dict) == std::vector<std::string>{"a", "b"});
  CHECK(dict.at("a").as_int() == 3);
  // A list appended to after it was memoized: the memo shares the object, as in Python.
  const Value shared = read_pickle_bytes(ops({']', 0x94, 'K', 1, 'a', 'h', 0, 0x86, '.'}), "t");
  CHECK((shared.item(0).size() == 1 && shared.item(1).size() == 1));
}

TEST_CASE("pickle: Value accessors explain what is wrong", "[pickle]") {
  const Value v = read_pickle_file(kFixtures + "containers_p4.pkl");
  try {
    v.at("nope");
    FAIL("missing key accepted");
  } catch (const hcp::Error& error) {
    const std::string m = error.what();
    CHECK(contains(m, "missing key 'nope'"));
    CHECK(contains(m, "available keys: 'none', 'true', 'false'"));
    CHECK(contains(m, "more)"));  // 27 keys: the listing is capped
  }
  CHECK(v.find("nope") == nullptr);
  CHECK_THROWS_WITH(v.at("small").as_string(), "pickle value: expected str, got int");
  CHECK_THROWS_WITH(v.at("list").at("x"), "pickle value: expected dict, got list");
  CHECK_THROWS_WITH(v.at("int_keys").at_int(6),
                    Catch::Contains("missing key 6; available keys: 5, -1"));
  CHECK_THROWS_WITH(v.at("tuple2").item(2), Catch::Contains("index 2 out of range"));
  CHECK_THROWS_AS(v.at("str").as_double(), hcp::Error);
  CHECK_THROWS_AS(v.at("float").as_int(), hcp::Error);
  const Value arrays = read_pickle_file(kFixtures + "arrays_p4.pkl");
  CHECK_THROWS_WITH(arrays.at("f32").as_double(),
                    "pickle value: expected float, got ndarray (float32 array (2, 3))");
  CHECK_THROWS_WITH(read_pickle_file(kFixtures + "no_such_file.pkl"),
                    Catch::Contains("cannot open pickle file"));
}

TEST_CASE("pickle: corrupted fixtures never crash", "[pickle]") {
  // Deterministic byte flips: every outcome must be a Value or an hcp::Error.
  uint64_t state = 0x9e3779b97f4a7c15u;
  auto next = [&state]() {
    state = state * 6364136223846793005u + 1442695040888963407u;
    return static_cast<std::size_t>(state >> 33);
  };
  int parsed = 0, refused = 0;
  for (const std::string name : {"arrays_p4.pkl", "containers_p4.pkl", "py2_p2.pkl"}) {
    const std::string original = slurp(kFixtures + name);
    for (int trial = 0; trial < 1500; ++trial) {
      std::string bytes = original;
      const std::size_t flips = 1 + next() % 4;
      for (std::size_t i = 0; i < flips; ++i) {
        bytes[next() % bytes.size()] = static_cast<char>(next() & 0xff);
      }
      try {
        read_pickle_bytes(bytes, name);
        ++parsed;
      } catch (const hcp::Error&) {
        ++refused;
      }
    }
  }
  CHECK(parsed + refused == 4500);
  CHECK(refused > 0);
}
