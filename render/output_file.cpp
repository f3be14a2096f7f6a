#include "render/output_file.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "core/input_file.hpp"
#include "core/output.hpp"
#include "render/render_error.hpp"

namespace shoal::render {

PartialFile::PartialFile(std::filesystem::path final_path) : name_(std::move(final_path)) {
  const std::filesystem::path& f = name_.final_path();
  if (f.empty() || f.filename().empty()) throw RenderError("output path '" + f.string() + "' names no file");
  if (const std::string why = sim::path_problem("output", f.string()); !why.empty()) throw RenderError(why);
  if (std::filesystem::is_directory(f)) throw RenderError("cannot write " + f.string() + ": it is a directory");
  // Created afresh, never through a link planted at the .partial name (sim::PartialPath::open_fresh).
  try {
    ::close(name_.open_fresh());
  } catch (const sim::OutputError& e) {
    throw RenderError(std::string("cannot write ") + e.what());
  }
}

void PartialFile::commit() {
  std::error_code ec;
  const auto size = std::filesystem::file_size(temp(), ec);
  if (ec || size == 0) throw RenderError(temp().string() + " is missing or empty after writing it");
  try {
    name_.commit();
  } catch (const sim::OutputError& e) {
    throw RenderError(e.what());
  }
}

}  // namespace shoal::render
