#pragma once
// Run outputs that never look complete when they are not: every file is written under a
// temporary name and renamed into place only when it is whole.
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <string_view>

#include "core/partial_path.hpp"
#include "core/sha256.hpp"

namespace shoal::sim {

/// An output could not be written; the message names the file and the cause.
class OutputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// A file written to "<path>.partial" and renamed to <path> by commit(); removed if never committed.
class AtomicFile {
 public:
  /// Opens "<path>.partial" for writing; throws OutputError naming the file.
  explicit AtomicFile(std::filesystem::path path);
  /// Reopens an earlier run's file to continue it (resume): "<path>.partial" if it exists, else
  /// <path> (renamed back to .partial so that it does not look complete while the run goes on),
  /// cut back to `keep` bytes. Throws OutputError if neither exists or it is shorter than `keep`.
  /// `prefix`, when given, is the SHA-256 context of those `keep` bytes (already read to verify
  /// them); otherwise they are hashed again when a digest is first asked for.
  AtomicFile(std::filesystem::path path, std::uint64_t keep, const Sha256* prefix = nullptr);
  ~AtomicFile();
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  /// Appends bytes (buffered); throws OutputError on a write error (disk full, I/O error).
  void write(std::string_view bytes);
  /// Flushes, syncs and renames into place; throws OutputError on failure.
  void commit();
  /// Removes the temporary file without committing (or, after keep_partial_on_discard(), leaves
  /// it under its .partial name for a later resume).
  void discard();
  /// Bytes written so far (buffered ones included).
  std::uint64_t size() const { return size_; }
  /// Hands buffered bytes to the OS (so a checkpoint may record size()); throws OutputError.
  void flush();
  /// Cuts the file back to `bytes` (<= size()); throws OutputError.
  void truncate(std::uint64_t bytes);
  /// Hex SHA-256 of the size() bytes written so far, from the running context (the file is read
  /// again only after a truncate() cut into hashed bytes); flushes first.
  std::string sha256();
  /// From now on a failed run leaves the .partial file in place: a checkpoint refers to it.
  void keep_partial_on_discard() { name_.keep(); }
  /// Final path of the file.
  const std::filesystem::path& path() const { return name_.final_path(); }

 private:
  void fail(const char* what);
  PartialPath name_;
  std::FILE* f_ = nullptr;
  std::string buf_;
  std::uint64_t size_ = 0;
  Sha256 hash_;  // of the size_ bytes written, when hash_valid_
  bool hash_valid_ = true;
};

/// Rows of comma-separated values with shortest round-trip number formatting.
class CsvWriter {
 public:
  /// Starts the file with its header line.
  CsvWriter(std::filesystem::path path, std::string_view header);
  /// Continues an earlier run's file cut back to `keep` bytes (see AtomicFile).
  CsvWriter(std::filesystem::path path, std::uint64_t keep, const Sha256* prefix = nullptr);
  /// Appends a number field (integers exactly, doubles shortest round-trip; NaN as an empty field).
  CsvWriter& operator<<(double v);
  /// Appends an integer field.
  CsvWriter& operator<<(std::int64_t v);
  /// Appends a field that is missing (empty).
  CsvWriter& empty();
  /// Ends the row.
  void end_row();
  /// Completes the file (see AtomicFile::commit).
  void commit() {
    flush();
    file_.commit();
  }
  /// Final path.
  const std::filesystem::path& path() const { return file_.path(); }
  /// Bytes of complete rows so far.
  std::uint64_t size() const { return file_.size() + row_.size(); }
  /// Hands complete rows to the OS (before a checkpoint records size()).
  void sync() {
    flush();
    file_.flush();
  }
  /// Cuts the file back to `bytes`, a size() taken earlier at a row boundary.
  void truncate(std::uint64_t bytes) {
    flush();
    file_.truncate(bytes);
  }
  /// Hex SHA-256 of the size() bytes of complete rows so far (see AtomicFile::sha256).
  std::string sha256() {
    flush();
    return file_.sha256();
  }
  /// See AtomicFile::keep_partial_on_discard.
  void keep_partial_on_discard() { file_.keep_partial_on_discard(); }

 private:
  void sep();
  void flush();
  AtomicFile file_;
  std::string row_;
  bool first_ = true;
};

/// Writes a whole file atomically.
void write_file_atomic(const std::filesystem::path& path, std::string_view bytes);

}  // namespace shoal::sim
