#include "core/partial_path.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "core/output.hpp"

namespace shoal::sim {

namespace fs = std::filesystem;

fs::path partial_name(const fs::path& final_path) {
  fs::path p = final_path;
  p += ".partial";
  return p;
}

PartialPath::PartialPath(fs::path final_path) : final_(std::move(final_path)), temp_(partial_name(final_)) {}

void PartialPath::adopt() {
  std::error_code ec;
  const bool have_temp = fs::exists(temp_, ec), have_final = fs::exists(final_, ec);
  if (have_temp && have_final)
    throw OutputError(final_.string() + ": cannot resume: both it and its .partial exist; remove the stale one");
  if (!have_temp) {
    if (!have_final) throw OutputError(final_.string() + ": cannot resume: the file is missing");
    fs::rename(final_, temp_, ec);
    if (ec) throw OutputError(final_.string() + ": cannot resume: cannot rename to .partial: " + ec.message());
  }
  keep_ = true;
}

void PartialPath::commit() {
  std::error_code ec;
  fs::rename(temp_, final_, ec);
  if (ec) {
    // The rename's reason, taken before the cleanup overwrites ec ("cannot rename into place:
    // Success" was the cleanup's result).
    const std::string why = ec.message();
    fs::remove(temp_, ec);
    throw OutputError(final_.string() + ": cannot rename into place: " + why);
  }
  committed_ = true;
}

int PartialPath::open_fresh() const {
  // Never through a link: whatever is at the temporary name (a stale .partial of a killed run, or
  // a link planted there) is removed, itself and not its target, and the file is created anew;
  // O_EXCL | O_NOFOLLOW refuse anything that appears between the two.
  if (::unlink(temp_.c_str()) != 0 && errno != ENOENT) {
    const int e = errno;
    throw OutputError(temp_.string() + ": cannot remove the stale temporary file: " + std::strerror(e));
  }
  const int fd = ::open(temp_.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0644);
  if (fd < 0) {
    const int e = errno;
    throw OutputError(final_.string() + ": cannot create file: " + std::strerror(e));
  }
  return fd;
}

void PartialPath::discard() noexcept {
  if (committed_ || keep_) return;
  std::error_code ec;
  fs::remove(temp_, ec);
}

}  // namespace shoal::sim
