#include "io/hdf5_trajectory.hpp"

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>

namespace shoal::sim {

namespace fs = std::filesystem;

// The chunk layout and filters of an existing file (its /x), whatever the scene says now.
void Hdf5Trajectory::adopt_layout(hid_t x, const std::function<CheckpointError(const std::string&)>& refuse) {
  const hid_t dcpl = checked(H5Dget_create_plist(x), "property list");
  hsize_t chunk[2] = {1, 1};
  const int rank = H5Pget_chunk(dcpl, 2, chunk);
  unsigned flags = 0, cd[4] = {0, 0, 0, 0};
  std::size_t ncd = 4;
  const bool deflate = H5Pget_filter_by_id2(dcpl, H5Z_FILTER_DEFLATE, &flags, &ncd, cd, 0, nullptr, nullptr) >= 0;
  std::size_t nsh = 0;
  shuffle_ = H5Pget_filter_by_id2(dcpl, H5Z_FILTER_SHUFFLE, &flags, &nsh, nullptr, 0, nullptr, nullptr) >= 0;
  H5Pclose(dcpl);
  H5Eclear2(H5E_DEFAULT);
  if (rank != 2 || chunk[0] < 1 || chunk[1] < 1 || chunk[1] > n_ + kChunkAgents || chunk[0] > (1u << 20))
    throw refuse("/x is not chunked as agents.h5 is");
  chunk_frames_ = chunk[0];
  chunk_agents_ = chunk[1];
  level_ = deflate ? std::max(1, static_cast<int>(cd[0])) : 0;
}

// A hard kill left agents.h5.partial unclosed: its metadata may be inconsistent (what made
// writes into it crash; docs/robustness.md, "After a hard kill"), though a child process has read its first `frames`
// frames and found them the checkpoint's. Those frames are copied into a fresh file (same
// layout and filters), which replaces it; the damaged file is only ever read.
void Hdf5Trajectory::rebuild(const fs::path& dir, std::uint64_t frames, const Chain& expect) {
  const hid_t old = H5Fopen(partial_.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  std::vector<hid_t> ids(sets_.size(), -1);
  auto close_old = [&] {
    for (hid_t& id : ids)
      if (id >= 0) H5Dclose(id), id = -1;
    if (old >= 0) H5Fclose(old);
  };
  auto refuse = [&](const std::string& why) {
    close_old();
    close();
    return CheckpointError(partial_.string() + ": cannot resume: " + why +
                           "; not resumed, the folder is left as it was");
  };
  if (old < 0) throw refuse("not a readable HDF5 file: " + hdf5_reason());
  for (std::size_t d = 0; d < sets_.size(); ++d)
    if ((ids[d] = H5Dopen2(old, sets_[d].name, H5P_DEFAULT)) < 0)
      throw refuse(std::string("no dataset /") + sets_[d].name);
  adopt_layout(ids[2], refuse);
  PartialPath fresh(dir / "agents.h5.rebuild");  // removed unless it replaces the damaged file
  try {
    create(fresh.temp());
  } catch (...) {
    close_old();
    throw;
  }
  allocate();
  chain_ = chain_start();
  try {
    const Chain got = chain_datasets(ids, 0, frames, chain_start(),
                                     [&](hsize_t, hsize_t k, const std::vector<std::vector<std::uint8_t>>& buf) {
                                       for (hsize_t f = 0; f < k; ++f) {
                                         const std::size_t slot = static_cast<std::size_t>(frames_ - row_start_);
                                         std::memcpy(&times_[slot], buf[0].data() + f * 8, 8);
                                         std::memcpy(&steps_[slot], buf[1].data() + f * 8, 8);
                                         for (std::size_t d = 2; d < sets_.size(); ++d) {
                                           const std::size_t row = n_ * sets_[d].size;
                                           std::memcpy(frame_ptr(d, slot), buf[d].data() + f * row, row);
                                         }
                                         end_frame(slot);
                                       }
                                     });
    if (got != expect || chain_ != expect) throw refuse("its frames changed while it was being copied");
  } catch (const OutputError& e) {
    close_old();
    close();
    throw;
  }
  close_old();
  set_extent(frames_);
  if (::rename(fresh.temp().c_str(), partial_.c_str()) != 0) {
    const int e = errno;
    close();
    throw OutputError(partial_.string() + ": cannot replace it with its rebuilt copy: " + std::strerror(e));
  }
  name_.keep();                 // the checkpoint refers to it
  attributes_written_ = false;  // the scene's attributes go on with the next frame
}

void Hdf5Trajectory::reopen(std::uint64_t frames) {
  std::error_code ec;
  // Checked where it lies before it is renamed (docs/robustness.md): a refused resume leaves the
  // folder as it was, and is an input problem (exit 2).
  const bool have_temp = fs::exists(partial_, ec);
  const fs::path& at = have_temp ? partial_ : path_;
  if (!have_temp && !fs::exists(path_, ec))
    throw CheckpointError(path_.string() + ": cannot resume: the file is missing");
  file_ = H5Fopen(at.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  auto refuse = [&](const std::string& why) {
    for (Dataset& d : sets_)
      if (d.id >= 0) {
        H5Dclose(d.id);
        d.id = -1;
      }
    if (file_ >= 0) H5Fclose(file_);
    file_ = -1;
    return CheckpointError(at.string() + ": cannot resume: " + why + "; not resumed, the folder is left as it was");
  };
  if (file_ < 0) throw refuse("not a readable HDF5 file: " + hdf5_reason());
  for (Dataset& d : sets_) {
    d.id = H5Dopen2(file_, d.name, H5P_DEFAULT);
    if (d.id < 0) throw refuse(std::string("no dataset /") + d.name);
    const hid_t space = H5Dget_space(d.id);
    hsize_t dims[2] = {0, 0};
    const int rank = H5Sget_simple_extent_dims(space, dims, nullptr);
    H5Sclose(space);
    if (rank != (d.per_agent ? 2 : 1) || (d.per_agent && dims[1] != n_) || dims[0] < frames)
      throw refuse(std::string("/") + d.name + " has the wrong shape or fewer frames than the checkpoint recorded");
  }
  // The chunk shape and filters are the file's, whatever the scene says now.
  adopt_layout(sets_[2].id, refuse);
  if (!have_temp) {
    fs::rename(path_, partial_, ec);  // the open file follows the rename
    if (ec) throw refuse("cannot rename to .partial: " + ec.message());
  }
  name_.keep();  // the checkpoint refers to it
  attributes_written_ = true;
  frames_ = frames;
  row_start_ = frames - frames % chunk_frames_;
  set_extent(frames);
}

}  // namespace shoal::sim
