#include "hcp/core/digest.h"

#include <cstdio>
#include <fstream>
#include <vector>

#include "hcp/core/error.h"

namespace hcp {

Digest& Digest::add(std::string_view bytes) {
  for (unsigned char c : bytes) {
    state_ ^= c;
    state_ *= 0x100000001B3ULL;
  }
  return *this;
}

std::string Digest::hex() const {
  char text[17];
  std::snprintf(text, sizeof text, "%016llx", static_cast<unsigned long long>(state_));
  return text;
}

std::string digest_text(std::string_view text) { return Digest().add(text).hex(); }

std::string digest_file(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path.string() + ": cannot read the file to digest it");
  Digest digest;
  std::vector<char> buffer(1 << 20);
  while (in) {
    in.read(buffer.data(), static_cast<std::streamsize>(buffer.size()));
    digest.add(std::string_view(buffer.data(), static_cast<size_t>(in.gcount())));
  }
  if (in.bad()) throw Error(path.string() + ": read error while digesting the file");
  return digest.hex();
}

}  // namespace hcp
