#pragma once
// Results appear complete or not at all: videos and plots go through sim::PartialPath, the one
// temporary-name-then-rename protocol of every output, with the renderer's checks on top.
#include <filesystem>

#include "core/partial_path.hpp"

namespace shoal::render {

using sim::partial_name;

/// A file being written as `<final>.partial`; commit() renames it to the final name, the
/// destructor removes it if commit() never ran. The parent folder must exist and be writable.
class PartialFile {
 public:
  /// Creates the temporary file (empty) to prove the folder is writable; throws RenderError.
  explicit PartialFile(std::filesystem::path final_path);

  /// The temporary name to write to.
  const std::filesystem::path& temp() const { return name_.temp(); }
  /// The name it will have.
  const std::filesystem::path& final_path() const { return name_.final_path(); }
  /// Checks the temporary file is not empty and renames it; throws RenderError.
  void commit();

 private:
  sim::PartialPath name_;
};

}  // namespace shoal::render
