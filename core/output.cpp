#include "core/output.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>

namespace shoal::sim {

namespace fs = std::filesystem;

AtomicFile::AtomicFile(fs::path final_path) : name_(std::move(final_path)) {
  const int fd = name_.open_fresh();  // never through a link planted at the .partial name
  f_ = ::fdopen(fd, "wb");
  if (!f_) {
    const int e = errno;
    ::close(fd);
    throw OutputError(path().string() + ": cannot create file: " + std::strerror(e));
  }
  buf_.reserve(1 << 20);
}

AtomicFile::AtomicFile(fs::path final_path, std::uint64_t keep, const Sha256* prefix) : name_(std::move(final_path)) {
  name_.adopt();  // the checkpoint refers to this file: never delete it
  const fs::path& partial = name_.temp();
  std::error_code ec;
  const std::uint64_t have = fs::file_size(partial, ec);
  if (ec || have < keep)
    throw OutputError(partial.string() + ": cannot resume: it has " + std::to_string(ec ? 0 : have) +
                      " bytes, the checkpoint recorded " + std::to_string(keep));
  const int fd = ::open(partial.c_str(), O_RDWR | O_NOFOLLOW | O_CLOEXEC);  // a link there is refused
  if (fd < 0 || !(f_ = ::fdopen(fd, "r+b"))) {
    const int e = errno;
    if (fd >= 0) ::close(fd);
    throw OutputError(partial.string() + ": cannot reopen: " + std::strerror(e));
  }
  size_ = have;
  truncate(keep);
  hash_valid_ = false;  // the kept bytes were written by an earlier process
  if (prefix && prefix->length() == keep) {
    hash_ = *prefix;
    hash_valid_ = true;
  }
  buf_.reserve(1 << 20);
}

AtomicFile::~AtomicFile() { discard(); }

std::string AtomicFile::sha256() {
  flush();
  if (!hash_valid_) {
    hash_ = file_prefix_sha256(name_.temp(), size_);
    hash_valid_ = true;
  }
  return hash_.hex();
}

void AtomicFile::flush() {
  if (!f_) throw OutputError(path().string() + ": write after close");
  if (!buf_.empty() && std::fwrite(buf_.data(), 1, buf_.size(), f_) != buf_.size()) fail("write failed");
  buf_.clear();
  if (std::fflush(f_) != 0) fail("write failed");
}

void AtomicFile::truncate(std::uint64_t bytes) {
  flush();
  if (bytes > size_) throw OutputError(path().string() + ": cannot extend by truncation");
  if (bytes < size_) hash_valid_ = false;  // hashed again from the file when next asked
  if (::ftruncate(fileno(f_), static_cast<off_t>(bytes)) != 0) fail("truncate failed");
  if (std::fseek(f_, static_cast<long>(bytes), SEEK_SET) != 0) fail("seek failed");
  size_ = bytes;
}

void AtomicFile::fail(const char* what) {
  const int e = errno;
  discard();
  throw OutputError(path().string() + ": " + what + ": " + std::strerror(e));
}

void AtomicFile::write(std::string_view bytes) {
  if (!f_) throw OutputError(path().string() + ": write after close");
  buf_.append(bytes);
  size_ += bytes.size();
  if (hash_valid_) hash_.update(bytes);
  if (buf_.size() >= (1u << 20)) {
    if (std::fwrite(buf_.data(), 1, buf_.size(), f_) != buf_.size()) fail("write failed");
    buf_.clear();
  }
}

void AtomicFile::commit() {
  if (!f_) throw OutputError(path().string() + ": commit after close");
  if (!buf_.empty() && std::fwrite(buf_.data(), 1, buf_.size(), f_) != buf_.size()) fail("write failed");
  buf_.clear();
  if (std::fflush(f_) != 0) fail("write failed");
  if (::fsync(fileno(f_)) != 0 && errno != EINVAL) fail("sync failed");
  std::FILE* f = f_;
  f_ = nullptr;
  if (std::fclose(f) != 0) {
    const int e = errno;
    name_.discard();
    throw OutputError(path().string() + ": close failed: " + std::strerror(e));
  }
  name_.commit();
}

void AtomicFile::discard() {
  if (!f_) return;
  // With a kept name (a checkpoint refers to it) what is buffered goes out too, best effort: the
  // checkpoint's length cuts it back anyway. Otherwise the temporary is removed.
  if (!buf_.empty()) (void)std::fwrite(buf_.data(), 1, buf_.size(), f_);
  std::fclose(f_);
  f_ = nullptr;
  name_.discard();
}

CsvWriter::CsvWriter(fs::path path, std::string_view header) : file_(std::move(path)) {
  file_.write(header);
  file_.write("\n");
}

CsvWriter::CsvWriter(fs::path path, std::uint64_t keep, const Sha256* prefix) : file_(std::move(path), keep, prefix) {}

void CsvWriter::sep() {
  if (!first_) row_ += ',';
  first_ = false;
}

CsvWriter& CsvWriter::operator<<(double v) {
  sep();
  if (std::isnan(v)) return *this;
  char buf[32];
  auto r = std::to_chars(buf, buf + sizeof buf, v);
  row_.append(buf, r.ptr);
  return *this;
}

CsvWriter& CsvWriter::operator<<(std::int64_t v) {
  sep();
  char buf[24];
  auto r = std::to_chars(buf, buf + sizeof buf, v);
  row_.append(buf, r.ptr);
  return *this;
}

CsvWriter& CsvWriter::empty() {
  sep();
  return *this;
}

void CsvWriter::end_row() {
  row_ += '\n';
  first_ = true;
  if (row_.size() >= (1u << 16)) flush();
}

void CsvWriter::flush() {
  file_.write(row_);
  row_.clear();
}

void write_file_atomic(const fs::path& path, std::string_view bytes) {
  AtomicFile f(path);
  f.write(bytes);
  f.commit();
}

}  // namespace shoal::sim
