#include "sim/partial_path.hpp"

#include "sim/output.hpp"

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
    fs::remove(temp_, ec);
    throw OutputError(final_.string() + ": cannot rename into place: " + ec.message());
  }
  committed_ = true;
}

void PartialPath::discard() noexcept {
  if (committed_ || keep_) return;
  std::error_code ec;
  fs::remove(temp_, ec);
}

}  // namespace shoal::sim
