// Byte-level helpers shared by the two halves of the pickle reader: the unpickler
// (hcp/data/pickle_reader.cpp, which decodes opcode arguments) and the value model
// (hcp/data/pickle_value.cpp, which decodes NdArray elements and writes messages).
// Internal: included by those two files only.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

namespace hcp::pickle::detail {

/// Text from the file goes into error messages; keep every message on one readable line.
inline std::string quoted(const std::string& text) {
  constexpr std::size_t kMaxShown = 80;
  std::string out = "'";
  for (std::size_t i = 0; i < text.size() && i < kMaxShown; ++i) {
    const auto c = static_cast<unsigned char>(text[i]);
    if (c == '\'' || c == '\\') {
      out += '\\';
      out += static_cast<char>(c);
    } else if (c < 0x20 || c == 0x7f) {
      static const char* const kHex = "0123456789abcdef";
      out += "\\x";
      out += kHex[c >> 4];
      out += kHex[c & 0xf];
    } else {
      out += static_cast<char>(c);
    }
  }
  if (text.size() > kMaxShown) out += "...";
  return out + "'";
}

inline std::string shape_text(const std::vector<int64_t>& shape) {
  std::string out = "(";
  for (std::size_t i = 0; i < shape.size(); ++i) {
    if (i > 0) out += ", ";
    out += std::to_string(shape[i]);
  }
  if (shape.size() == 1) out += ",";
  return out + ")";
}

/// Reinterprets two's-complement bits without relying on implementation-defined conversions.
inline int64_t to_signed(uint64_t bits) {
  int64_t value;
  std::memcpy(&value, &bits, sizeof value);
  return value;
}

inline uint64_t load_le(const char* p, std::size_t n) {
  uint64_t v = 0;
  for (std::size_t i = 0; i < n; ++i) v |= uint64_t{static_cast<unsigned char>(p[i])} << (8 * i);
  return v;
}

/// Sign-extends an n-byte little-endian two's-complement integer (1 <= n <= 8).
inline int64_t load_le_signed(const char* p, std::size_t n) {
  uint64_t v = load_le(p, n);
  if (n < 8 && (v >> (8 * n - 1)) & 1) v |= ~uint64_t{0} << (8 * n);
  return to_signed(v);
}

inline double bits_to_double(uint64_t bits) {
  double d;
  std::memcpy(&d, &bits, sizeof d);
  return d;
}

/// Multiplies with an overflow check so that hostile shapes cannot wrap around to small sizes.
inline bool checked_mul(int64_t a, int64_t b, int64_t* out) {
  if (a != 0 && b > std::numeric_limits<int64_t>::max() / a) return false;
  *out = a * b;
  return true;
}

}  // namespace hcp::pickle::detail
