#include "io/hdf5_trajectory.hpp"

#include <algorithm>
#include <array>
#include <cstring>
#include <limits>

#include "io/xdmf.hpp"
#include "sim/row_snapshot.hpp"

namespace shoal::sim {

namespace fs = std::filesystem;

Hdf5Trajectory::Hdf5Trajectory(const Scene& scene, const fs::path& dir, std::size_t agents, int deflate, bool estimates,
                               std::uint64_t expected_frames, const TrajectoryResume* resume, const std::string& run_id)
    : scene_(&scene),
      name_(dir / "agents.h5"),
      path_(name_.final_path()),
      partial_(name_.temp()),
      xmf_(dir / "agents.xmf"),
      n_(agents),
      run_id_(run_id) {
  // No library shutdown at exit: after a failed write (full disk) HDF5 1.10 keeps the file it
  // could not close in its table and crashes closing it again at exit. Every file is closed here.
  H5dont_atexit();
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);  // errors become OutputError, not stderr noise
  for (const H5Column& c : agents_h5_datasets(estimates)) {
    const AgentColumn& a = *c.column;
    const std::size_t from =
        a.source == RowSource::kState || a.source == RowSource::kDerived ? agent_column_of(a.source, a.name) : 0;
    sets_.push_back(
        {c.name(), a.unit.data(), a.description.data(), c.per_agent, native_type(a.type), c.size(), &a, from});
  }
  if (resume) {
    Chain expect{};
    if (!chain_of_hex(resume->chain, expect))
      throw CheckpointError(path_.string() + ": cannot resume: no verified frame chain");
    if (resume->rebuild) {
      rebuild(dir, resume->position, expect);  // allocates
      return;
    }
    reopen(resume->position);
    allocate();
    load_partial_row();
    chain_ = expect;
    return;
  }
  level_ = deflate;
  chunk_agents_ = std::max<hsize_t>(1, std::min<hsize_t>(n_, kChunkAgents));
  // No longer than the run: a short run's chunks are not mostly padding.
  chunk_frames_ = std::clamp<hsize_t>(kChunkElements / chunk_agents_, 1, kMaxChunkFrames);
  chunk_frames_ = std::max<hsize_t>(1, std::min<hsize_t>(chunk_frames_, expected_frames));
  create(partial_);
  allocate();
}

void Hdf5Trajectory::write(const RowSnapshot& r) {
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);  // per thread: this one is the output thread
  if (!attributes_written_) {
    scene_attributes(*scene_);
    attributes_written_ = true;
  }
  const auto& c = r.col;
  const std::size_t slot = static_cast<std::size_t>(frames_ - row_start_);
  times_[slot] = r.t;
  steps_[slot] = r.step;
  std::array<double*, kDerivedColumns> derived{};
  for (std::size_t d = 2; d < sets_.size(); ++d) {
    const Dataset& s = sets_[d];
    std::uint8_t* out = frame_ptr(d, slot);
    if (s.column->source == RowSource::kState) {
      auto* o = reinterpret_cast<double*>(out);
      if (c[s.from].size() == n_)
        std::memcpy(o, c[s.from].data(), n_ * 8);
      else
        std::fill(o, o + n_, std::numeric_limits<double>::quiet_NaN());  // an estimate, navigation off
    } else if (s.column->source == RowSource::kDerived) {
      derived[s.from] = reinterpret_cast<double*>(out);
    } else if (s.column->source == RowSource::kMode) {
      std::memcpy(out, r.mode.data(), n_);
    }
  }
  for (std::size_t i = 0; i < n_; ++i) {
    const auto v = derive_agent_values(r, i);
    for (std::size_t k = 0; k < kDerivedColumns; ++k) derived[k][i] = v[k];
  }
  end_frame(slot);
}

void Hdf5Trajectory::truncate(std::uint64_t frames) {
  if (frames > frames_) throw OutputError(path_.string() + ": cannot extend by truncation");
  if (frames < frames_) chain_valid_ = false;  // chained again from the file when next asked
  if (frames >= row_start_) {
    frames_ = frames;  // the buffered row is rewritten whole at its next flush
  } else {
    // Back into a chunk row already written: reload that row's frames into the buffer.
    frames_ = frames;
    row_start_ = frames - frames % chunk_frames_;
    load_partial_row();
  }
  set_extent(frames_);
}

void Hdf5Trajectory::sync() {
  if (frames_ > row_start_) flush_row();
  set_extent(frames_);
  check(H5Fflush(file_, H5F_SCOPE_GLOBAL), "flush");
}

void Hdf5Trajectory::commit() {
  sync();
  std::vector<double> times(frames_);
  read_rows(sets_[0], 0, frames_, times.data());
  if (close() < 0) fail("close");
  name_.commit();
  write_agents_xdmf(xmf_, path_.filename().string(), sets_, n_, frames_, times);
}

std::string Hdf5Trajectory::digest() {
  if (!chain_valid_) {
    // Frames [0, row_start_) are in the file in whole chunk rows, the rest in the buffer.
    chain_ = chain_start();
    std::vector<hid_t> ids;
    for (const Dataset& d : sets_) ids.push_back(d.id);
    chain_ = chain_datasets(ids, 0, row_start_, chain_);
    for (std::uint64_t f = row_start_; f < frames_; ++f) chain_ = chain_slot(static_cast<std::size_t>(f - row_start_));
    chain_valid_ = true;
  }
  return chain_hex(chain_);
}

// The chain over the frame in buffer slot `slot`.
Chain Hdf5Trajectory::chain_slot(std::size_t slot) {
  return chain_next(chain_, times_[slot], steps_[slot], sets_.size(), [&](std::size_t d) {
    return std::pair<const void*, std::size_t>(frame_ptr(d, slot), n_ * sets_[d].size);
  });
}

// The frame in buffer slot `slot` is complete: chain it, count it, write the row when full.
void Hdf5Trajectory::end_frame(std::size_t slot) {
  if (chain_valid_) chain_ = chain_slot(slot);
  ++frames_;
  if (frames_ - row_start_ == chunk_frames_) {
    flush_row();
    row_start_ = frames_;
  }
}

// Frames [first, first + count) of the datasets `ids` (in sets_ order) of an open file, read in
// blocks of bounded size and chained on from `c`; `copy` (optional) gets each block too.
Chain Hdf5Trajectory::chain_datasets(
    const std::vector<hid_t>& ids, hsize_t first, hsize_t count, Chain c,
    const std::function<void(hsize_t, hsize_t, const std::vector<std::vector<std::uint8_t>>&)>& copy) {
  std::size_t frame_bytes = 16;
  for (std::size_t d = 2; d < sets_.size(); ++d) frame_bytes += n_ * sets_[d].size;
  const hsize_t block = std::max<hsize_t>(1, (hsize_t{64} << 20) / frame_bytes);
  std::vector<std::vector<std::uint8_t>> buf(sets_.size());
  for (hsize_t f0 = first; f0 < first + count; f0 += block) {
    const hsize_t k = std::min(block, first + count - f0);
    for (std::size_t d = 0; d < sets_.size(); ++d) {
      buf[d].resize(static_cast<std::size_t>(k) * (sets_[d].per_agent ? n_ : 1) * sets_[d].size);
      Dataset at = sets_[d];
      at.id = ids[d];
      read_rows(at, f0, k, buf[d].data());
    }
    for (hsize_t f = 0; f < k; ++f) {
      double t;
      std::int64_t step;
      std::memcpy(&t, buf[0].data() + f * 8, 8);
      std::memcpy(&step, buf[1].data() + f * 8, 8);
      c = chain_next(c, t, step, sets_.size(), [&](std::size_t d) {
        const std::size_t row = n_ * sets_[d].size;
        return std::pair<const void*, std::size_t>(buf[d].data() + f * row, row);
      });
    }
    if (copy) copy(f0, k, buf);
  }
  return c;
}

void Hdf5Trajectory::allocate() {
  times_.assign(chunk_frames_, 0.0);
  steps_.assign(chunk_frames_, 0);
  rows_.resize(sets_.size());
  for (std::size_t d = 0; d < sets_.size(); ++d)
    if (sets_[d].per_agent) rows_[d].resize(chunk_frames_ * n_ * sets_[d].size);
}

void Hdf5Trajectory::set_extent(std::uint64_t frames) {
  for (Dataset& d : sets_) {
    const hsize_t dims[2] = {frames, n_};
    check(H5Dset_extent(d.id, dims), "extend");
  }
}

// Reads frames [first, first + count) of dataset d into `out` (frame-major).
void Hdf5Trajectory::read_rows(Dataset& d, hsize_t first, hsize_t count, void* out) {
  if (count == 0) return;
  const hid_t file_space = checked(H5Dget_space(d.id), "dataspace");
  const hsize_t start[2] = {first, 0}, cnt[2] = {count, n_};
  const int rank = d.per_agent ? 2 : 1;
  herr_t r = H5Sselect_hyperslab(file_space, H5S_SELECT_SET, start, nullptr, cnt, nullptr);
  const hid_t mem = H5Screate_simple(rank, cnt, nullptr);
  if (r >= 0 && mem >= 0) r = H5Dread(d.id, d.type, mem, file_space, H5P_DEFAULT, out);
  const std::string why = r < 0 || mem < 0 ? hdf5_reason() : std::string();
  if (mem >= 0) H5Sclose(mem);
  H5Sclose(file_space);
  if (!why.empty()) throw OutputError(partial_.string() + ": HDF5 read failed: " + why);
}

// The frames [row_start_, frames_) already in the file, back into the buffer (resume, truncate).
void Hdf5Trajectory::load_partial_row() {
  const hsize_t count = frames_ - row_start_;
  read_rows(sets_[0], row_start_, count, times_.data());
  read_rows(sets_[1], row_start_, count, steps_.data());
  for (std::size_t d = 2; d < sets_.size(); ++d) read_rows(sets_[d], row_start_, count, rows_[d].data());
}

herr_t Hdf5Trajectory::close() {
  herr_t r = 0;
  for (Dataset& d : sets_) {
    if (d.id >= 0 && H5Dclose(d.id) < 0) r = -1;
    d.id = -1;
  }
  if (file_ >= 0 && H5Fclose(file_) < 0) r = -1;
  file_ = -1;
  return r;
}

}  // namespace shoal::sim
