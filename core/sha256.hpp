#pragma once
// SHA-256 (OpenSSL's EVP) for scenes, plans, checkpoints and run.json's file list, and a running
// context for the streams a run appends to (a checkpoint records the digest of each output's
// bytes so far without reading the file again).
#include <array>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>

struct evp_md_ctx_st;

namespace shoal::sim {

/// Hex SHA-256 of bytes.
std::string sha256_hex(std::string_view bytes);

/// Hex SHA-256 of a file's bytes, read in blocks; throws OutputError when it cannot be read.
std::string file_sha256(const std::filesystem::path& path);

/// An incremental SHA-256: update() as bytes are appended, hex() for the digest of everything so
/// far (a copy of the context is finalised; the stream goes on). Copyable.
class Sha256 {
 public:
  Sha256();
  ~Sha256();
  Sha256(const Sha256& o);
  Sha256& operator=(const Sha256& o);
  /// Appends bytes to the hashed stream.
  void update(const void* data, std::size_t n);
  void update(std::string_view s) { update(s.data(), s.size()); }
  /// The digest of the bytes so far (raw 32 bytes); the context is not changed.
  std::array<std::uint8_t, 32> digest() const;
  /// The digest of the bytes so far as 64 hex digits.
  std::string hex() const;
  /// Bytes hashed so far.
  std::uint64_t length() const { return length_; }

 private:
  evp_md_ctx_st* ctx_;
  std::uint64_t length_ = 0;
};

/// Hex of raw bytes (lower case).
std::string hex_bytes(const std::uint8_t* p, std::size_t n);

/// SHA-256 of the first `length` bytes of a file, as a running context (to go on appending);
/// throws OutputError when it cannot be read or is shorter.
Sha256 file_prefix_sha256(const std::filesystem::path& path, std::uint64_t length);

}  // namespace shoal::sim
