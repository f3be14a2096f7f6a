#include "render/output_file.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "render/render_error.hpp"
#include "sim/input_file.hpp"

namespace shoal::render {

std::filesystem::path partial_name(const std::filesystem::path& final_path) {
  std::filesystem::path p = final_path;
  p += ".partial";
  return p;
}

PartialFile::PartialFile(std::filesystem::path final_path)
    : final_(std::move(final_path)), temp_(partial_name(final_)) {
  if (final_.empty() || final_.filename().empty())
    throw RenderError("output path '" + final_.string() + "' names no file");
  if (const std::string why = sim::path_problem("output", final_.string()); !why.empty()) throw RenderError(why);
  if (std::filesystem::is_directory(final_))
    throw RenderError("cannot write " + final_.string() + ": it is a directory");
  const int fd = ::open(temp_.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) throw RenderError("cannot write " + temp_.string() + ": " + std::strerror(errno));
  ::close(fd);
}

PartialFile::~PartialFile() {
  if (committed_) return;
  std::error_code ec;
  std::filesystem::remove(temp_, ec);
}

void PartialFile::commit() {
  std::error_code ec;
  const auto size = std::filesystem::file_size(temp_, ec);
  if (ec || size == 0) throw RenderError(temp_.string() + " is missing or empty after writing it");
  std::filesystem::rename(temp_, final_, ec);
  if (ec) throw RenderError("cannot rename " + temp_.string() + " to " + final_.string() + ": " + ec.message());
  committed_ = true;
}

}  // namespace shoal::render
