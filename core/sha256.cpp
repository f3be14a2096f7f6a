#include "core/sha256.hpp"

#include <fcntl.h>
#include <openssl/evp.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <memory>
#include <vector>

#include "core/output.hpp"

namespace shoal::sim {

namespace fs = std::filesystem;

std::string hex_bytes(const std::uint8_t* digest, std::size_t len) {
  static const char* hex = "0123456789abcdef";
  std::string out;
  for (std::size_t i = 0; i < len; ++i) {
    out += hex[digest[i] >> 4];
    out += hex[digest[i] & 15];
  }
  return out;
}

std::string sha256_hex(std::string_view bytes) {
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned int len = 0;
  EVP_Digest(bytes.data(), bytes.size(), digest, &len, EVP_sha256(), nullptr);
  return hex_bytes(digest, len);
}

std::string file_sha256(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw OutputError(path.string() + ": cannot read to hash it: " + std::strerror(errno));
  Sha256 h;
  std::vector<char> buf(1 << 20);
  while (in) {
    in.read(buf.data(), static_cast<std::streamsize>(buf.size()));
    h.update(buf.data(), static_cast<std::size_t>(in.gcount()));
  }
  if (in.bad()) throw OutputError(path.string() + ": read error while hashing it");
  return h.hex();
}

Sha256::Sha256() : ctx_(EVP_MD_CTX_new()) {
  if (!ctx_ || EVP_DigestInit_ex(ctx_, EVP_sha256(), nullptr) != 1) throw std::bad_alloc();
}

Sha256::~Sha256() { EVP_MD_CTX_free(ctx_); }

Sha256::Sha256(const Sha256& o) : ctx_(EVP_MD_CTX_new()), length_(o.length_) {
  if (!ctx_ || EVP_MD_CTX_copy_ex(ctx_, o.ctx_) != 1) throw std::bad_alloc();
}

Sha256& Sha256::operator=(const Sha256& o) {
  if (this != &o) {
    if (EVP_MD_CTX_copy_ex(ctx_, o.ctx_) != 1) throw std::bad_alloc();
    length_ = o.length_;
  }
  return *this;
}

void Sha256::update(const void* data, std::size_t n) {
  if (n == 0) return;
  EVP_DigestUpdate(ctx_, data, n);
  length_ += n;
}

std::array<std::uint8_t, 32> Sha256::digest() const {
  std::unique_ptr<EVP_MD_CTX, decltype(&EVP_MD_CTX_free)> copy(EVP_MD_CTX_new(), EVP_MD_CTX_free);
  if (!copy || EVP_MD_CTX_copy_ex(copy.get(), ctx_) != 1) throw std::bad_alloc();
  std::array<std::uint8_t, 32> out{};
  unsigned int len = 0;
  EVP_DigestFinal_ex(copy.get(), out.data(), &len);
  return out;
}

std::string Sha256::hex() const {
  const auto d = digest();
  return hex_bytes(d.data(), d.size());
}

Sha256 file_prefix_sha256(const fs::path& path, std::uint64_t length) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_NOFOLLOW | O_CLOEXEC);
  if (fd < 0) {
    const int e = errno;
    throw OutputError(path.string() + ": cannot read to hash it: " + std::strerror(e));
  }
  Sha256 h;
  std::vector<char> buf(1 << 20);
  std::uint64_t left = length;
  while (left > 0) {
    const ssize_t got = ::read(fd, buf.data(), static_cast<std::size_t>(std::min<std::uint64_t>(left, buf.size())));
    if (got < 0 && errno == EINTR) continue;
    if (got <= 0) {
      const int e = errno;
      ::close(fd);
      throw OutputError(path.string() + (got == 0 ? ": shorter than expected while hashing it"
                                                  : ": read error while hashing it: " + std::string(std::strerror(e))));
    }
    h.update(buf.data(), static_cast<std::size_t>(got));
    left -= static_cast<std::uint64_t>(got);
  }
  ::close(fd);
  return h;
}

}  // namespace shoal::sim
