#pragma once
// Results appear complete or not at all: write under a temporary name beside the final one, then
// rename on success; on abort, delete what was written.
#include <filesystem>

namespace shoal::render {

/// A file being written as `<final>.partial`; commit() renames it to the final name, the
/// destructor removes it if commit() never ran. The parent folder must exist and be writable.
class PartialFile {
 public:
  /// Creates the temporary file (empty) to prove the folder is writable; throws RenderError.
  explicit PartialFile(std::filesystem::path final_path);
  ~PartialFile();
  PartialFile(const PartialFile&) = delete;
  PartialFile& operator=(const PartialFile&) = delete;

  /// The temporary name to write to.
  const std::filesystem::path& temp() const { return temp_; }
  /// The name it will have.
  const std::filesystem::path& final_path() const { return final_; }
  /// Checks the temporary file is not empty and renames it; throws RenderError.
  void commit();

 private:
  std::filesystem::path final_, temp_;
  bool committed_ = false;
};

/// The temporary name for `final_path`: same folder, ".partial" appended.
std::filesystem::path partial_name(const std::filesystem::path& final_path);

}  // namespace shoal::render
