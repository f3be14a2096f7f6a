#include "io/hdf5_trajectory.hpp"

#include <omp.h>
#include <zlib.h>

#include <algorithm>
#include <cstring>

namespace shoal::sim {

namespace {

// HDF5's shuffle filter (H5Zshuffle.c): byte j of element i goes to j * count + i.
void shuffle_bytes(const std::uint8_t* in, std::uint8_t* out, std::size_t count, std::size_t size) {
  if (size == 1) {
    std::memcpy(out, in, count);
    return;
  }
  for (std::size_t i = 0; i < count; ++i)
    for (std::size_t j = 0; j < size; ++j) out[j * count + i] = in[i * size + j];
}

}  // namespace

// Writes the buffered chunk row [row_start_, frames_) (padded to whole chunks).
void Hdf5Trajectory::flush_row() {
  const hsize_t count = frames_ - row_start_;
  set_extent(frames_);
  {  // /t and /step: ordinary hyperslab writes (HDF5 filters these small chunks itself)
    const std::pair<Dataset*, const void*> small[] = {{&sets_[0], times_.data()}, {&sets_[1], steps_.data()}};
    for (const auto& [d, data] : small) {
      const hid_t file_space = checked(H5Dget_space(d->id), "dataspace");
      const hsize_t start[1] = {row_start_}, cnt[1] = {count};
      herr_t r = H5Sselect_hyperslab(file_space, H5S_SELECT_SET, start, nullptr, cnt, nullptr);
      const hid_t mem = H5Screate_simple(1, cnt, nullptr);
      if (r >= 0 && mem >= 0) r = H5Dwrite(d->id, d->type, mem, file_space, H5P_DEFAULT, data);
      const std::string why = r < 0 || mem < 0 ? hdf5_reason() : std::string();
      if (mem >= 0) H5Sclose(mem);
      H5Sclose(file_space);
      if (!why.empty()) throw OutputError(path_.string() + ": HDF5 write failed: " + why);
    }
  }
  // Per-agent columns: one task per (dataset, agent block), filtered in parallel, written in order.
  const hsize_t blocks = (n_ + chunk_agents_ - 1) / chunk_agents_;
  const std::size_t ntasks = (sets_.size() - 2) * blocks;
  if (tasks_.size() != ntasks) tasks_ = std::vector<Bytes>(ntasks);  // kept between rows: no new pages per row
  const auto nt = static_cast<std::ptrdiff_t>(ntasks);
  const std::size_t elements = static_cast<std::size_t>(chunk_frames_ * chunk_agents_);
  bool failed = false;
  // The team of the calling thread (the output thread's): one pair of scratch buffers a thread.
  const auto team = 2 * static_cast<std::size_t>(std::max(1, omp_get_max_threads()));
  if (scratch_.size() < team) scratch_.resize(team);
    // Uncompressed chunks are gathered and written one at a time below: nothing to do in parallel.
#pragma omp parallel for schedule(dynamic) if (n_ * count >= 4096 && level_ > 0)
  for (std::ptrdiff_t k = 0; k < nt; ++k) {
    Bytes& task = tasks_[static_cast<std::size_t>(k)];
    Bytes& scratch = scratch_[2 * static_cast<std::size_t>(omp_get_thread_num())];
    Bytes& shuffled = scratch_[2 * static_cast<std::size_t>(omp_get_thread_num()) + 1];
    const std::size_t d = 2 + static_cast<std::size_t>(k) / blocks;
    const hsize_t block = static_cast<hsize_t>(k) % blocks;
    const std::size_t size = sets_[d].size;
    const std::uint8_t* raw = nullptr;
    if (blocks == 1) {
      // One block spans every agent: the buffered row is the chunk, its unused frames zero.
      std::memset(rows_[d].data() + count * n_ * size, 0, (chunk_frames_ - count) * n_ * size);
      raw = rows_[d].data();
    } else if (level_ > 0) {
      raw = gather(d, block, count, scratch);
    }
    if (level_ <= 0) continue;
    if (shuffle_) {
      shuffled.resize(elements * size);
      shuffle_bytes(raw, shuffled.data(), elements, size);
      raw = shuffled.data();
    }
    uLongf out = compressBound(static_cast<uLong>(elements * size));
    task.resize(out);
    if (compress2(task.data(), &out, raw, static_cast<uLong>(elements * size), level_) != Z_OK) {
#pragma omp atomic write
      failed = true;
    }
    task.size = out;
  }
  if (failed) throw OutputError(path_.string() + ": zlib compression failed (out of memory)");
  for (std::size_t k = 0; k < ntasks; ++k) {
    const std::size_t d = 2 + k / blocks;
    const hsize_t offset[2] = {row_start_, (k % blocks) * chunk_agents_};
    const std::uint8_t* bytes = tasks_[k].data();
    std::size_t size = tasks_[k].size;
    if (level_ <= 0) {
      size = elements * sets_[d].size;
      bytes = blocks == 1 ? rows_[d].data() : gather(d, k % blocks, count, scratch_[0]);
    }
    const herr_t r = H5Dwrite_chunk(sets_[d].id, H5P_DEFAULT, 0, offset, size, bytes);
    if (r < 0) throw OutputError(path_.string() + ": HDF5 write failed: " + hdf5_reason());
  }
}

// Chunk (row, block) of per-agent dataset d copied out of the buffered row into `out`, zero
// padded past frames_ and past the last agent.
const std::uint8_t* Hdf5Trajectory::gather(std::size_t d, hsize_t block, hsize_t count, Bytes& out) const {
  const std::size_t size = sets_[d].size;
  const std::size_t elements = static_cast<std::size_t>(chunk_frames_ * chunk_agents_);
  out.resize(elements * size);
  std::memset(out.data(), 0, elements * size);
  const hsize_t a0 = block * chunk_agents_;
  const hsize_t an = std::min<hsize_t>(chunk_agents_, n_ - a0);
  for (hsize_t f = 0; f < count; ++f)
    std::memcpy(out.data() + f * chunk_agents_ * size, rows_[d].data() + (f * n_ + a0) * size, an * size);
  return out.data();
}

}  // namespace shoal::sim
