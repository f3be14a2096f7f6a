#pragma once
// SHA-256 (OpenSSL's EVP) for scenes, plans, checkpoints and run.json's file list.
#include <filesystem>
#include <string>
#include <string_view>

namespace shoal::sim {

/// Hex SHA-256 of bytes.
std::string sha256_hex(std::string_view bytes);

/// Hex SHA-256 of a file's bytes, read in blocks; throws OutputError when it cannot be read.
std::string file_sha256(const std::filesystem::path& path);

}  // namespace shoal::sim
