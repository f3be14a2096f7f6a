#include "render/output_file.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "render/render_error.hpp"
#include "sim/output.hpp"

namespace shoal::render {

PartialFile::PartialFile(std::filesystem::path final_path) : name_(std::move(final_path)) {
  const std::filesystem::path& f = name_.final_path();
  if (f.empty() || f.filename().empty()) throw RenderError("output path '" + f.string() + "' names no file");
  if (std::filesystem::is_directory(f)) throw RenderError("cannot write " + f.string() + ": it is a directory");
  const int fd = ::open(temp().c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) throw RenderError("cannot write " + temp().string() + ": " + std::strerror(errno));
  ::close(fd);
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
