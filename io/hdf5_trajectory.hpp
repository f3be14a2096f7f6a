#pragma once
// The agents.h5 writer (inside io/ only; made by make_trajectory_writer). Its members are defined
// by concern: writing frames, truncating and the frame chain (hdf5_trajectory.cpp), filtering and
// writing chunk rows (hdf5_chunks.cpp), creating the file and its provenance attributes
// (hdf5_create.cpp), reopening and rebuilding it for a resume (hdf5_resume.cpp); agents.xmf is
// xdmf.cpp's.
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "core/output.hpp"
#include "core/partial_path.hpp"
#include "io/checkpoint.hpp"
#include "io/frame_chain.hpp"
#include "io/hdf5_columns.hpp"
#include "io/trajectory_writer.hpp"

namespace shoal::sim {

// Agents per chunk (second dimension) and the chunk's target size in elements: a chunk of
// 2^16 values (512 KiB of doubles) holds about a thousand frames of a 49-agent fleet and four
// frames of 16384 agents, so both a small run (few chunks) and a huge one (bounded memory)
// write big, compressible blocks.
constexpr hsize_t kChunkAgents = 16384;
constexpr hsize_t kChunkElements = hsize_t{1} << 16;
constexpr hsize_t kMaxChunkFrames = 1024;

// A byte buffer whose pages are touched only when written (no zero fill: page faults are what a
// short run's HDF5 output costs most).
struct Bytes {
  std::unique_ptr<std::uint8_t[]> p;
  std::size_t capacity = 0, size = 0;
  void resize(std::size_t n) {
    if (n > capacity) {
      p.reset(new std::uint8_t[n]);
      capacity = n;
    }
    size = n;
  }
  std::uint8_t* data() { return p.get(); }
  const std::uint8_t* data() const { return p.get(); }
};

// One dataset of agents.h5 (agents_h5_datasets: the output schema's columns).
struct Dataset {
  const char* name;
  const char* units;
  const char* doc;
  bool per_agent;    // shape (frames, agents), else (frames)
  hid_t type;        // H5T_NATIVE_DOUBLE, H5T_NATIVE_INT64 or H5T_NATIVE_UINT8
  std::size_t size;  // bytes per element
  const AgentColumn* column;
  std::size_t from;  // kState: its RowSnapshot column; kDerived: its derive_agent_values index
  hid_t id = -1;
};

// agents.h5: /t and /step of shape (frames); one (frames, agents) dataset per column, chunked
// (chunk_frames, chunk_agents), shuffled and deflated; /id and /z (agents) for XDMF readers.
// Frames are buffered per chunk row; full chunks are filtered on all cores (the same shuffle and
// zlib stream HDF5's own filters make, so any reader decodes them) and written with
// H5Dwrite_chunk. A checkpoint (sync) writes the partial chunk row padded and keeps it in the
// buffer; the next write of that row replaces it.
class Hdf5Trajectory final : public TrajectoryWriter {
 public:
  Hdf5Trajectory(const Scene& scene, const std::filesystem::path& dir, std::size_t agents, int deflate, bool estimates,
                 std::uint64_t expected_frames, const TrajectoryResume* resume, const std::string& run_id);
  // The file is closed before name_ removes the temporary (unless committed or kept).
  ~Hdf5Trajectory() override { close(); }

  void write(const RowSnapshot& r) override;
  std::uint64_t position() const override { return frames_; }
  void truncate(std::uint64_t frames) override;
  void sync() override;
  void commit() override;
  void keep_partial_on_discard() override { name_.keep(); }
  std::string name() const override { return "agents.h5"; }
  std::string digest() override;

 private:
  [[noreturn]] void fail(const char* what) {
    throw OutputError(path_.string() + ": HDF5 " + what + " failed: " + hdf5_reason());
  }
  void check(herr_t r, const char* what) {
    if (r < 0) fail(what);
  }
  hid_t checked(hid_t id, const char* what) {
    if (id < 0) fail(what);
    return id;
  }

  Chain chain_slot(std::size_t slot);
  void end_frame(std::size_t slot);
  Chain chain_datasets(
      const std::vector<hid_t>& ids, hsize_t first, hsize_t count, Chain c,
      const std::function<void(hsize_t, hsize_t, const std::vector<std::vector<std::uint8_t>>&)>& copy = {});
  void adopt_layout(hid_t x, const std::function<CheckpointError(const std::string&)>& refuse);
  void rebuild(const std::filesystem::path& dir, std::uint64_t frames, const Chain& expect);
  // Frame `slot` of the buffered chunk row of per-agent dataset `d`.
  std::uint8_t* frame_ptr(std::size_t d, std::size_t slot) { return rows_[d].data() + slot * n_ * sets_[d].size; }
  void allocate();
  void set_extent(std::uint64_t frames);
  void flush_row();
  const std::uint8_t* gather(std::size_t d, hsize_t block, hsize_t count, Bytes& out) const;
  void read_rows(Dataset& d, hsize_t first, hsize_t count, void* out);
  void load_partial_row();
  hid_t make_dataset(const char* name, hid_t type, int rank, const hsize_t* dims, const hsize_t* maxdims,
                     const hsize_t* chunk, bool filters);
  void create(const std::filesystem::path& at);
  void scene_attributes(const Scene& scene);
  void reopen(std::uint64_t frames);
  void attribute(hid_t on, const char* name, const char* value);
  void int_attribute(hid_t on, const char* name, std::int64_t v);
  void real_attribute(hid_t on, const char* name, double v);
  herr_t close();

  const Scene* scene_;  // recorded on the root group with the first frame
  PartialPath name_;    // agents.h5 and its temporary (core/partial_path.hpp)
  const std::filesystem::path& path_;
  const std::filesystem::path& partial_;
  std::filesystem::path xmf_;
  hsize_t n_;
  std::string run_id_;
  Chain chain_ = chain_start();  // over frames [0, frames_), when chain_valid_
  bool chain_valid_ = true;
  hid_t file_ = -1;
  std::vector<Dataset> sets_;  // agents_h5_datasets: t, step, the per-agent columns; the estimates last
  hsize_t chunk_frames_ = 1, chunk_agents_ = 1;
  int level_ = 0;
  bool shuffle_ = false;
  std::uint64_t frames_ = 0, row_start_ = 0;
  std::vector<double> times_;
  std::vector<std::int64_t> steps_;
  std::vector<Bytes> rows_;     // per-agent datasets: the buffered chunk row, frame-major
  std::vector<Bytes> tasks_;    // one filtered chunk per (dataset, agent block), kept between rows
  std::vector<Bytes> scratch_;  // per thread: the gathered chunk and its shuffled bytes
  bool attributes_written_ = false;
};

}  // namespace shoal::sim
