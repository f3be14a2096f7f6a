#pragma once
// The one temporary-name-then-rename protocol of every output (CSV, HDF5, checkpoints, run.json,
// video, plots): a file is written as "<final>.partial" and renamed to <final> only when whole,
// so nothing half-written ever carries a final name.
#include <filesystem>

namespace shoal::sim {

/// The temporary name for `final_path`: same folder, ".partial" appended.
std::filesystem::path partial_name(const std::filesystem::path& final_path);

/// A final name and its temporary; removes the temporary when dropped, unless committed or kept.
class PartialPath {
 public:
  /// The pair for `final_path`; touches nothing on disk.
  explicit PartialPath(std::filesystem::path final_path);
  ~PartialPath() { discard(); }
  PartialPath(const PartialPath&) = delete;
  PartialPath& operator=(const PartialPath&) = delete;

  /// The name it will have.
  const std::filesystem::path& final_path() const { return final_; }
  /// The temporary name to write to.
  const std::filesystem::path& temp() const { return temp_; }

  /// For a resume: makes the temporary name hold an earlier run's file, renaming <final> back to
  /// .partial (so it does not look complete while the run goes on), and keeps it from then on.
  /// Throws OutputError if neither exists, or if both do.
  void adopt();
  /// Creates the temporary afresh and returns its descriptor (write only): anything already at that
  /// name is unlinked first, and it is opened O_CREAT | O_EXCL | O_NOFOLLOW, so a link planted there
  /// is never followed. Throws OutputError with the errno's text.
  int open_fresh() const;
  /// Renames the (synced, closed) temporary into place; throws OutputError with the cause.
  void commit();
  /// Removes the temporary now, unless committed or kept.
  void discard() noexcept;
  /// From now on the temporary survives a failed run: a checkpoint refers to it.
  void keep() { keep_ = true; }
  /// True once commit() succeeded.
  bool committed() const { return committed_; }

 private:
  std::filesystem::path final_, temp_;
  bool committed_ = false, keep_ = false;
};

}  // namespace shoal::sim
