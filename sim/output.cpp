#include "sim/output.hpp"

#include <unistd.h>

#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>

namespace shoal::sim {

namespace fs = std::filesystem;

AtomicFile::AtomicFile(fs::path path) : path_(std::move(path)), partial_(path_.string() + ".partial") {
  f_ = std::fopen(partial_.c_str(), "wb");
  if (!f_) throw OutputError(path_.string() + ": cannot create file: " + std::strerror(errno));
  buf_.reserve(1 << 20);
}

AtomicFile::AtomicFile(fs::path path, std::uint64_t keep)
    : path_(std::move(path)), partial_(path_.string() + ".partial") {
  std::error_code ec;
  if (!fs::exists(partial_, ec)) {
    if (!fs::exists(path_, ec)) throw OutputError(path_.string() + ": cannot resume: the file is missing");
    fs::rename(path_, partial_, ec);
    if (ec) throw OutputError(path_.string() + ": cannot resume: cannot rename to .partial: " + ec.message());
  } else if (fs::exists(path_, ec)) {
    throw OutputError(path_.string() + ": cannot resume: both it and its .partial exist; remove the stale one");
  }
  const std::uint64_t have = fs::file_size(partial_, ec);
  if (ec || have < keep)
    throw OutputError(partial_.string() + ": cannot resume: it has " + std::to_string(ec ? 0 : have) +
                      " bytes, the checkpoint recorded " + std::to_string(keep));
  f_ = std::fopen(partial_.c_str(), "r+b");
  if (!f_) throw OutputError(partial_.string() + ": cannot reopen: " + std::strerror(errno));
  keep_partial_ = true;  // the checkpoint refers to this file: never delete it
  size_ = have;
  truncate(keep);
  buf_.reserve(1 << 20);
}

AtomicFile::~AtomicFile() { discard(); }

void AtomicFile::flush() {
  if (!f_) throw OutputError(path_.string() + ": write after close");
  if (!buf_.empty() && std::fwrite(buf_.data(), 1, buf_.size(), f_) != buf_.size()) fail("write failed");
  buf_.clear();
  if (std::fflush(f_) != 0) fail("write failed");
}

void AtomicFile::truncate(std::uint64_t bytes) {
  flush();
  if (bytes > size_) throw OutputError(path_.string() + ": cannot extend by truncation");
  if (::ftruncate(fileno(f_), static_cast<off_t>(bytes)) != 0) fail("truncate failed");
  if (std::fseek(f_, static_cast<long>(bytes), SEEK_SET) != 0) fail("seek failed");
  size_ = bytes;
}

void AtomicFile::fail(const char* what) {
  const int e = errno;
  discard();
  throw OutputError(path_.string() + ": " + what + ": " + std::strerror(e));
}

void AtomicFile::write(std::string_view bytes) {
  if (!f_) throw OutputError(path_.string() + ": write after close");
  buf_.append(bytes);
  size_ += bytes.size();
  if (buf_.size() >= (1u << 20)) {
    if (std::fwrite(buf_.data(), 1, buf_.size(), f_) != buf_.size()) fail("write failed");
    buf_.clear();
  }
}

void AtomicFile::commit() {
  if (!f_) throw OutputError(path_.string() + ": commit after close");
  if (!buf_.empty() && std::fwrite(buf_.data(), 1, buf_.size(), f_) != buf_.size()) fail("write failed");
  buf_.clear();
  if (std::fflush(f_) != 0) fail("write failed");
  if (::fsync(fileno(f_)) != 0 && errno != EINVAL) fail("sync failed");
  if (std::fclose(f_) != 0) {
    f_ = nullptr;
    const int e = errno;
    std::error_code ec;
    fs::remove(partial_, ec);
    throw OutputError(path_.string() + ": close failed: " + std::strerror(e));
  }
  f_ = nullptr;
  std::error_code ec;
  fs::rename(partial_, path_, ec);
  if (ec) {
    fs::remove(partial_, ec);
    throw OutputError(path_.string() + ": cannot rename into place: " + ec.message());
  }
}

void AtomicFile::discard() {
  if (f_) {
    if (keep_partial_) {
      // Best effort: what is buffered goes out too; the checkpoint's length cuts it back anyway.
      if (!buf_.empty()) (void)std::fwrite(buf_.data(), 1, buf_.size(), f_);
      std::fclose(f_);
      f_ = nullptr;
      return;
    }
    std::fclose(f_);
    f_ = nullptr;
    std::error_code ec;
    fs::remove(partial_, ec);
  }
}

CsvWriter::CsvWriter(fs::path path, std::string_view header) : file_(std::move(path)) {
  file_.write(header);
  file_.write("\n");
}

CsvWriter::CsvWriter(fs::path path, std::uint64_t keep) : file_(std::move(path), keep) {}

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

void prepare_output_dir(const fs::path& dir, bool force) {
  std::error_code ec;
  if (fs::exists(dir, ec)) {
    if (!fs::is_directory(dir, ec)) throw OutputError(dir.string() + ": exists and is not a folder");
    if (!fs::is_empty(dir, ec) && !force)
      throw OutputError(dir.string() + ": folder exists and is not empty (use --force to overwrite its results)");
  } else {
    fs::create_directories(dir, ec);
    if (ec) throw OutputError(dir.string() + ": cannot create output folder: " + ec.message());
  }
  if (::access(dir.c_str(), W_OK) != 0)
    throw OutputError(dir.string() + ": output folder is not writable: " + std::strerror(errno));
}

void write_file_atomic(const fs::path& path, std::string_view bytes) {
  AtomicFile f(path);
  f.write(bytes);
  f.commit();
}

}  // namespace shoal::sim
