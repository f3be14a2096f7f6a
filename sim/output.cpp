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

AtomicFile::~AtomicFile() { discard(); }

void AtomicFile::fail(const char* what) {
  const int e = errno;
  discard();
  throw OutputError(path_.string() + ": " + what + ": " + std::strerror(e));
}

void AtomicFile::write(std::string_view bytes) {
  if (!f_) throw OutputError(path_.string() + ": write after close");
  buf_.append(bytes);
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
