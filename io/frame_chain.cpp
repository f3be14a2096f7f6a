#include "io/frame_chain.hpp"

#include <string_view>

namespace shoal::sim {

Chain chain_start() {
  Sha256 h;
  h.update(std::string_view("shoal agents.h5 frames"));
  return h.digest();
}

std::string chain_hex(const Chain& c) { return hex_bytes(c.data(), c.size()); }

bool chain_of_hex(const std::string& hex, Chain& out) {
  if (hex.size() != 64) return false;
  for (std::size_t i = 0; i < 32; ++i) {
    unsigned v = 0;
    for (int k = 0; k < 2; ++k) {
      const char ch = hex[2 * i + static_cast<std::size_t>(k)];
      const int x = ch >= '0' && ch <= '9' ? ch - '0' : ch >= 'a' && ch <= 'f' ? ch - 'a' + 10 : -1;
      if (x < 0) return false;
      v = v * 16 + static_cast<unsigned>(x);
    }
    out[i] = static_cast<std::uint8_t>(v);
  }
  return true;
}

}  // namespace shoal::sim
