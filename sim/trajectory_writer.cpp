#include "sim/trajectory_writer.hpp"

#include <unistd.h>

#include <hdf5.h>
#include <omp.h>
#include <zlib.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <limits>
#include <vector>

#include "kernels/unicycle.hpp"
#include "shoal/version.hpp"
#include "sim/checkpoint.hpp"
#include "sim/output.hpp"
#include "sim/scene_schema.hpp"
#include "sim/simulation.hpp"

namespace shoal::sim {

namespace fs = std::filesystem;

namespace {

// agents.csv: one row per agent per frame.
class CsvTrajectory final : public TrajectoryWriter {
 public:
  CsvTrajectory(const fs::path& dir, bool estimates, std::optional<std::uint64_t> resume_at) : estimates_(estimates) {
    if (resume_at) w_.emplace(dir / "agents.csv", *resume_at);
    else if (estimates) w_.emplace(dir / "agents.csv", std::string(kAgentsHeader) + std::string(kEstimateColumns));
    else w_.emplace(dir / "agents.csv", kAgentsHeader);
  }
  void write(const Simulation& sim) override {
    const FleetState& s = sim.state();
    const double t = sim.time();
    for (std::size_t i = 0; i < s.n; ++i) {
      const kernels::TrackingError e =
          kernels::tracking_error({s.x[i], s.y[i], s.theta[i]}, s.xd[i], s.yd[i], s.thetad[i]);
      *w_ << sim.step_index() << t << static_cast<std::int64_t>(i) << s.x[i] << s.y[i] << s.theta[i] << s.u1[i]
         << s.u2[i] << s.xd[i] << s.yd[i] << s.thetad[i] << s.vd[i] << s.wd[i] << e.zx << e.zy << e.ztheta
         << static_cast<std::int64_t>(s.mode[i]);
      if (estimates_) *w_ << estimate(s.wf_x, i) << estimate(s.wf_y, i) << estimate(s.wp_x, i) << estimate(s.wp_y, i);
      w_->end_row();
    }
  }
  std::uint64_t position() const override { return w_->size(); }
  void truncate(std::uint64_t p) override { w_->truncate(p); }
  void sync() override { w_->sync(); }
  void commit() override { w_->commit(); }
  void keep_partial_on_discard() override { w_->keep_partial_on_discard(); }
  std::string name() const override { return "agents.csv"; }

 private:
  // A navigation column's value; NaN (an empty field) when navigation is off and it is not sized.
  static double estimate(const Column<double>& c, std::size_t i) {
    return i < c.size() ? c[i] : std::numeric_limits<double>::quiet_NaN();
  }
  std::optional<CsvWriter> w_;
  bool estimates_ = false;
};

// The innermost message of the HDF5 error stack (for a write error, the OS's reason).
std::string hdf5_reason() {
  std::string reason;
  H5Ewalk2(
      H5E_DEFAULT, H5E_WALK_UPWARD,
      [](unsigned n, const H5E_error2_t* e, void* out) -> herr_t {
        if (n == 0 && e->desc) *static_cast<std::string*>(out) = e->desc;
        return 0;
      },
      &reason);
  H5Eclear2(H5E_DEFAULT);
  // The sec2 driver puts the OS's message at the end: "... error message = 'No space left on device'".
  const auto at = reason.find("error message = '");
  if (at != std::string::npos) {
    reason = reason.substr(at + 17);
    reason = reason.substr(0, reason.find('\''));
  }
  return reason.empty() ? "unknown HDF5 error" : reason;
}

// One dataset of agents.h5.
struct Dataset {
  const char* name;
  const char* units;
  const char* doc;
  bool per_agent;  // shape (frames, agents), else (frames)
  hid_t type;      // H5T_NATIVE_DOUBLE, H5T_NATIVE_INT64 or H5T_NATIVE_UINT8
  std::size_t size;  // bytes per element
  hid_t id = -1;
};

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

// HDF5's shuffle filter (H5Zshuffle.c): byte j of element i goes to j * count + i.
void shuffle_bytes(const std::uint8_t* in, std::uint8_t* out, std::size_t count, std::size_t size) {
  if (size == 1) {
    std::memcpy(out, in, count);
    return;
  }
  for (std::size_t i = 0; i < count; ++i)
    for (std::size_t j = 0; j < size; ++j) out[j * count + i] = in[i * size + j];
}

// agents.h5: /t and /step of shape (frames); one (frames, agents) dataset per column, chunked
// (chunk_frames, chunk_agents), shuffled and deflated; /id and /z (agents) for XDMF readers.
// Frames are buffered per chunk row; full chunks are filtered on all cores (the same shuffle and
// zlib stream HDF5's own filters make, so any reader decodes them) and written with
// H5Dwrite_chunk. A checkpoint (sync) writes the partial chunk row padded and keeps it in the
// buffer; the next write of that row replaces it.
class Hdf5Trajectory final : public TrajectoryWriter {
 public:
  Hdf5Trajectory(const fs::path& dir, std::size_t agents, int deflate, bool estimates, std::uint64_t expected_frames,
                 std::optional<std::uint64_t> resume_at)
      : name_(dir / "agents.h5"), path_(name_.final_path()), partial_(name_.temp()), xmf_(dir / "agents.xmf"),
        n_(agents) {
    // No library shutdown at exit: after a failed write (full disk) HDF5 1.10 keeps the file it
    // could not close in its table and crashes closing it again at exit. Every file is closed here.
    H5dont_atexit();
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);  // errors become OutputError, not stderr noise
    const hid_t f64 = H5T_NATIVE_DOUBLE, i64 = H5T_NATIVE_INT64, u8 = H5T_NATIVE_UINT8;
    sets_ = {{"t", "s", "simulated time of the frame", false, f64, 8},
              {"step", "1", "navigation steps completed at t", false, i64, 8},
              {"x", "m", "position x", true, f64, 8},
              {"y", "m", "position y", true, f64, 8},
              {"theta", "rad", "heading", true, f64, 8},
              {"u1", "m/s", "control input: forward speed", true, f64, 8},
              {"u2", "rad/s", "control input: turn rate", true, f64, 8},
              {"xd", "m", "reference position x_d", true, f64, 8},
              {"yd", "m", "reference position y_d", true, f64, 8},
              {"thetad", "rad", "reference heading theta_d", true, f64, 8},
              {"vd", "m/s", "reference speed v_d", true, f64, 8},
              {"wd", "rad/s", "reference turn rate w_d", true, f64, 8},
              {"zx", "m", "tracking error along the heading (5.15)", true, f64, 8},
              {"zy", "m", "tracking error across the heading (5.15)", true, f64, 8},
              {"ztheta", "rad", "heading error theta_d - theta, wrapped (5.15)", true, f64, 8},
              {"mode", "1", "agent mode (see the legend attribute)", true, u8, 1}};
    if (estimates) {  // output.estimates: datasets 16..19
      sets_.push_back({"wf_x", "m", "food estimate w^f x (4.4)", true, f64, 8});
      sets_.push_back({"wf_y", "m", "food estimate w^f y (4.4)", true, f64, 8});
      sets_.push_back({"wp_x", "m", "predator estimate w^p x (4.4); meaningful while the predator is active", true, f64, 8});
      sets_.push_back({"wp_y", "m", "predator estimate w^p y (4.4); meaningful while the predator is active", true, f64, 8});
    }
    if (resume_at) {
      reopen(*resume_at);
    } else {
      level_ = deflate;
      chunk_agents_ = std::max<hsize_t>(1, std::min<hsize_t>(n_, kChunkAgents));
      // No longer than the run: a short run's chunks are not mostly padding.
      chunk_frames_ = std::clamp<hsize_t>(kChunkElements / chunk_agents_, 1, kMaxChunkFrames);
      chunk_frames_ = std::max<hsize_t>(1, std::min<hsize_t>(chunk_frames_, expected_frames));
      create();
    }
    allocate();
    if (resume_at) load_partial_row();
  }
  // The file is closed before name_ removes the temporary (unless committed or kept).
  ~Hdf5Trajectory() override { close(); }

  void write(const Simulation& sim) override {
    if (!attributes_written_) {
      scene_attributes(sim.scene());
      attributes_written_ = true;
    }
    const FleetState& s = sim.state();
    const std::size_t slot = static_cast<std::size_t>(frames_ - row_start_);
    times_[slot] = sim.time();
    steps_[slot] = sim.step_index();
    const std::array<const Column<double>*, 10> cols = {&s.x, &s.y, &s.theta, &s.u1, &s.u2,
                                                        &s.xd, &s.yd, &s.thetad, &s.vd, &s.wd};
    for (std::size_t c = 0; c < cols.size(); ++c) std::memcpy(frame_ptr(2 + c, slot), cols[c]->data(), n_ * 8);
    auto* zx = reinterpret_cast<double*>(frame_ptr(12, slot));
    auto* zy = reinterpret_cast<double*>(frame_ptr(13, slot));
    auto* zt = reinterpret_cast<double*>(frame_ptr(14, slot));
    for (std::size_t i = 0; i < n_; ++i) {
      const kernels::TrackingError e =
          kernels::tracking_error({s.x[i], s.y[i], s.theta[i]}, s.xd[i], s.yd[i], s.thetad[i]);
      zx[i] = e.zx;
      zy[i] = e.zy;
      zt[i] = e.ztheta;
    }
    std::memcpy(frame_ptr(15, slot), s.mode.data(), n_);
    if (sets_.size() > 16) {
      const std::array<const Column<double>*, 4> est = {&s.wf_x, &s.wf_y, &s.wp_x, &s.wp_y};
      for (std::size_t c = 0; c < est.size(); ++c) {
        auto* out = reinterpret_cast<double*>(frame_ptr(16 + c, slot));
        if (est[c]->size() == n_) std::memcpy(out, est[c]->data(), n_ * 8);
        else std::fill(out, out + n_, std::numeric_limits<double>::quiet_NaN());  // navigation off
      }
    }
    ++frames_;
    if (frames_ - row_start_ == chunk_frames_) {
      flush_row();
      row_start_ = frames_;
    }
  }
  std::uint64_t position() const override { return frames_; }
  void truncate(std::uint64_t frames) override {
    if (frames > frames_) throw OutputError(path_.string() + ": cannot extend by truncation");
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
  void sync() override {
    if (frames_ > row_start_) flush_row();
    set_extent(frames_);
    check(H5Fflush(file_, H5F_SCOPE_GLOBAL), "flush");
  }
  void commit() override {
    sync();
    std::vector<double> times(frames_);
    read_rows(sets_[0], 0, frames_, times.data());
    if (close() < 0) fail("close");
    name_.commit();
    write_xdmf(times);
  }
  void keep_partial_on_discard() override { name_.keep(); }
  std::string name() const override { return "agents.h5"; }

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

  // Frame `slot` of the buffered chunk row of per-agent dataset `d`.
  std::uint8_t* frame_ptr(std::size_t d, std::size_t slot) {
    return rows_[d].data() + slot * n_ * sets_[d].size;
  }

  void allocate() {
    times_.assign(chunk_frames_, 0.0);
    steps_.assign(chunk_frames_, 0);
    rows_.resize(sets_.size());
    for (std::size_t d = 0; d < sets_.size(); ++d)
      if (sets_[d].per_agent) rows_[d].resize(chunk_frames_ * n_ * sets_[d].size);
    scratch_.resize(2 * static_cast<std::size_t>(std::max(1, omp_get_max_threads())));
  }

  void set_extent(std::uint64_t frames) {
    for (Dataset& d : sets_) {
      const hsize_t dims[2] = {frames, n_};
      check(H5Dset_extent(d.id, dims), "extend");
    }
  }

  // Writes the buffered chunk row [row_start_, frames_) (padded to whole chunks).
  void flush_row() {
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
  const std::uint8_t* gather(std::size_t d, hsize_t block, hsize_t count, Bytes& out) const {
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

  // Reads frames [first, first + count) of dataset d into `out` (frame-major).
  void read_rows(Dataset& d, hsize_t first, hsize_t count, void* out) {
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
  void load_partial_row() {
    const hsize_t count = frames_ - row_start_;
    read_rows(sets_[0], row_start_, count, times_.data());
    read_rows(sets_[1], row_start_, count, steps_.data());
    for (std::size_t d = 2; d < sets_.size(); ++d) read_rows(sets_[d], row_start_, count, rows_[d].data());
  }

  hid_t make_dataset(const char* name, hid_t type, int rank, const hsize_t* dims, const hsize_t* maxdims,
                     const hsize_t* chunk, bool filters) {
    const hid_t space = checked(H5Screate_simple(rank, dims, maxdims), "dataspace");
    const hid_t dcpl = checked(H5Pcreate(H5P_DATASET_CREATE), "property list");
    check(H5Pset_chunk(dcpl, rank, chunk), "chunking");
    if (filters && level_ > 0) {
      check(H5Pset_shuffle(dcpl), "shuffle");
      check(H5Pset_deflate(dcpl, static_cast<unsigned>(level_)), "deflate");
    }
    const hid_t id = H5Dcreate2(file_, name, type, space, H5P_DEFAULT, dcpl, H5P_DEFAULT);
    H5Pclose(dcpl);
    H5Sclose(space);
    return checked(id, "dataset creation");
  }

  void create() {
    // Never through a link planted at the .partial name: remove whatever is there (itself, not
    // its target) and create exclusively (HDF5's EXCL is O_CREAT | O_EXCL, which follows no link).
    if (::unlink(partial_.c_str()) != 0 && errno != ENOENT) {
      const int e = errno;
      throw OutputError(partial_.string() + ": cannot remove the stale temporary file: " + std::strerror(e));
    }
    file_ = H5Fcreate(partial_.c_str(), H5F_ACC_EXCL, H5P_DEFAULT, H5P_DEFAULT);
    if (file_ < 0) throw OutputError(path_.string() + ": cannot create file: " + hdf5_reason());
    shuffle_ = level_ > 0;
    for (Dataset& d : sets_) {
      const hsize_t dims[2] = {0, n_}, maxdims[2] = {H5S_UNLIMITED, n_};
      const hsize_t chunk[2] = {d.per_agent ? chunk_frames_ : hsize_t{1024}, chunk_agents_};
      d.id = make_dataset(d.name, d.type, d.per_agent ? 2 : 1, dims, maxdims, chunk, true);
      attribute(d.id, "units", d.units);
      attribute(d.id, "description", d.doc);
    }
    attribute(sets_[15].id, "legend", "0 forage, 1 evade, 2 captured");
    // /id and /z: per-agent constants, so that XDMF readers get ids and a z = 0 plane.
    {
      const hsize_t dims[1] = {n_}, chunk[1] = {std::min<hsize_t>(std::max<hsize_t>(n_, 1), kChunkElements)};
      std::vector<std::int64_t> ids(n_);
      for (std::size_t i = 0; i < n_; ++i) ids[i] = static_cast<std::int64_t>(i);
      const std::vector<double> zeros(n_, 0.0);
      const hid_t id = make_dataset("id", H5T_NATIVE_INT64, 1, dims, dims, chunk, true);
      const hid_t z = make_dataset("z", H5T_NATIVE_DOUBLE, 1, dims, dims, chunk, true);
      herr_t r = n_ > 0 ? H5Dwrite(id, H5T_NATIVE_INT64, H5S_ALL, H5S_ALL, H5P_DEFAULT, ids.data()) : 0;
      if (r >= 0 && n_ > 0) r = H5Dwrite(z, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, zeros.data());
      attribute(id, "units", "1");
      attribute(id, "description", "agent id (the id column of agents.csv)");
      attribute(z, "units", "m");
      attribute(z, "description", "zeros: the model is planar; z for 3-D readers (agents.xmf)");
      H5Dclose(id);
      H5Dclose(z);
      check(r, "write");
    }
    attribute(file_, "layout",
              "shoal agents.h5 v2: /t, /step (frames); /<column> (frames, agents); /id, /z (agents); "
              "agents.xmf describes it for ParaView and VisIt");
    int_attribute(file_, "agents", static_cast<std::int64_t>(n_));
    int_attribute(file_, "chunk_frames", static_cast<std::int64_t>(chunk_frames_));
  }

  // The run's provenance on the root group: the scene text, every resolved parameter, the seed.
  void scene_attributes(const Scene& scene) {
    SceneParams p = scene.params;
    std::string params;
    for (const KeySpec& k : scene_keys()) params += std::string(k.key) + " = " + value_text(k, p) + "\n";
    std::string overrides;
    for (const std::string& o : scene.overrides) overrides += o + "\n";
    attribute(file_, "scene", scene.text.empty() ? " " : scene.text.c_str());
    attribute(file_, "scene_path", scene.origin.empty() ? " " : scene.origin.c_str());
    attribute(file_, "scene_sha256", scene.sha256.empty() ? " " : scene.sha256.c_str());
    attribute(file_, "overrides", overrides.empty() ? " " : overrides.c_str());
    attribute(file_, "parameters", params.c_str());
    attribute(file_, "shoal_version", (std::string(kVersion) + " (" + kGitRevision + ")").c_str());
    int_attribute(file_, "seed", p.scene.seed);
    real_attribute(file_, "dt", p.scene.dt);
    real_attribute(file_, "h", scene.h());
    int_attribute(file_, "output_every", p.output.every);
  }

  void reopen(std::uint64_t frames) {
    std::error_code ec;
    // Checked where it lies before it is renamed (issue 15, class 7): a refused resume leaves the
    // folder as it was, and is an input problem (exit 2).
    const bool have_temp = fs::exists(partial_, ec);
    const fs::path& at = have_temp ? partial_ : path_;
    if (!have_temp && !fs::exists(path_, ec)) throw CheckpointError(path_.string() + ": cannot resume: the file is missing");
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
    const hid_t dcpl = checked(H5Dget_create_plist(sets_[2].id), "property list");
    hsize_t chunk[2] = {1, 1};
    const int rank = H5Pget_chunk(dcpl, 2, chunk);
    unsigned flags = 0, cd[4] = {0, 0, 0, 0};
    std::size_t ncd = 4;
    const bool deflate = H5Pget_filter_by_id2(dcpl, H5Z_FILTER_DEFLATE, &flags, &ncd, cd, 0, nullptr, nullptr) >= 0;
    std::size_t nsh = 0;
    shuffle_ = H5Pget_filter_by_id2(dcpl, H5Z_FILTER_SHUFFLE, &flags, &nsh, nullptr, 0, nullptr, nullptr) >= 0;
    H5Pclose(dcpl);
    H5Eclear2(H5E_DEFAULT);
    if (rank != 2 || chunk[0] < 1 || chunk[1] < 1 || chunk[1] > n_ + kChunkAgents)
      throw refuse("/x is not chunked as agents.h5 is");
    chunk_frames_ = chunk[0];
    chunk_agents_ = chunk[1];
    level_ = deflate ? std::max(1, static_cast<int>(cd[0])) : 0;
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

  // agents.xmf: one Uniform grid of n points per frame, in a temporal collection; each frame's
  // geometry and fields are hyperslabs (row `frame`) of the (frames, agents) datasets. Streamed
  // frame by frame into its .partial file.
  void write_xdmf(const std::vector<double>& times) const {
    AtomicFile out(xmf_);
    const std::string n = std::to_string(n_), shape = std::to_string(frames_) + " " + n;
    const std::string file = path_.filename().string();
    std::string o;

    o += "<?xml version=\"1.0\" ?>\n<!DOCTYPE Xdmf SYSTEM \"Xdmf.dtd\" []>\n"
         "<!-- shoal: the trajectory in agents.h5 as a time series of points (ParaView, VisIt). -->\n"
         "<Xdmf Version=\"2.0\">\n <Domain>\n"
         "  <Grid Name=\"agents\" GridType=\"Collection\" CollectionType=\"Temporal\">\n";
    // One frame's text, built once with \x01 where the frame index goes and \x02 for its time.
    auto slab = [&](const std::string& indent, const Dataset& d) {
      const bool u8 = d.size == 1;
      return indent + "<DataItem ItemType=\"HyperSlab\" Dimensions=\"1 " + n + "\" Type=\"HyperSlab\">\n" + indent +
             " <DataItem Dimensions=\"3 2\" Format=\"XML\">\x01 0 1 1 1 " + n + "</DataItem>\n" + indent +
             " <DataItem Dimensions=\"" + shape + "\" NumberType=\"" +
             (u8 ? "UChar\" Precision=\"1\"" : "Float\" Precision=\"8\"") + " Format=\"HDF\">" + file + ":/" +
             d.name + "</DataItem>\n" + indent + "</DataItem>\n";
    };
    std::string t = "   <Grid Name=\"frame \x01\" GridType=\"Uniform\">\n    <Time Value=\"\x02\" />\n"
                    "    <Topology TopologyType=\"Polyvertex\" NumberOfElements=\"" + n +
                    "\" NodesPerElement=\"1\" />\n    <Geometry GeometryType=\"X_Y_Z\">\n" + slab("     ", sets_[2]) +
                    slab("     ", sets_[3]) + "     <DataItem Dimensions=\"" + n +
                    "\" NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">" + file + ":/z</DataItem>\n    </Geometry>\n";
    t += "    <Attribute Name=\"id\" AttributeType=\"Scalar\" Center=\"Node\">\n     <DataItem Dimensions=\"" + n +
         "\" NumberType=\"Int\" Precision=\"8\" Format=\"HDF\">" + file + ":/id</DataItem>\n    </Attribute>\n";
    for (std::size_t d = 4; d < sets_.size(); ++d)
      t += "    <Attribute Name=\"" + std::string(sets_[d].name) + "\" AttributeType=\"Scalar\" Center=\"Node\">\n" +
           slab("     ", sets_[d]) + "    </Attribute>\n";
    t += "   </Grid>\n";
    std::vector<std::pair<std::string, char>> pieces;  // text, then the marker after it (0 at the end)
    for (std::size_t at = 0;;) {
      const std::size_t m = t.find_first_of("\x01\x02", at);
      pieces.emplace_back(t.substr(at, m == std::string::npos ? std::string::npos : m - at),
                          m == std::string::npos ? '\0' : t[m]);
      if (m == std::string::npos) break;
      at = m + 1;
    }
    out.write(o);
    o.clear();
    char fbuf[32], tbuf[64];
    for (std::uint64_t f = 0; f < frames_; ++f) {
      const std::string_view fs(fbuf, static_cast<std::size_t>(std::to_chars(fbuf, fbuf + sizeof fbuf, f).ptr - fbuf));
      const std::string_view ts(tbuf, static_cast<std::size_t>(std::to_chars(tbuf, tbuf + sizeof tbuf, times[f]).ptr - tbuf));
      for (const auto& [text, marker] : pieces) {
        out.write(text);
        if (marker == '\x01') out.write(fs);
        else if (marker == '\x02') out.write(ts);
      }
    }
    o += "  </Grid>\n </Domain>\n</Xdmf>\n";
    out.write(o);
    out.commit();
  }

  void attribute(hid_t on, const char* name, const char* value) {
    const hid_t type = checked(H5Tcopy(H5T_C_S1), "string type");
    H5Tset_size(type, std::max<std::size_t>(1, std::strlen(value)));
    const hid_t scalar = checked(H5Screate(H5S_SCALAR), "dataspace");
    const hid_t a = checked(H5Acreate2(on, name, type, scalar, H5P_DEFAULT, H5P_DEFAULT), "attribute");
    check(H5Awrite(a, type, value), "attribute");
    H5Aclose(a);
    H5Sclose(scalar);
    H5Tclose(type);
  }
  void int_attribute(hid_t on, const char* name, std::int64_t v) {
    const hid_t scalar = checked(H5Screate(H5S_SCALAR), "dataspace");
    const hid_t a = checked(H5Acreate2(on, name, H5T_NATIVE_INT64, scalar, H5P_DEFAULT, H5P_DEFAULT), "attribute");
    check(H5Awrite(a, H5T_NATIVE_INT64, &v), "attribute");
    H5Aclose(a);
    H5Sclose(scalar);
  }
  void real_attribute(hid_t on, const char* name, double v) {
    const hid_t scalar = checked(H5Screate(H5S_SCALAR), "dataspace");
    const hid_t a = checked(H5Acreate2(on, name, H5T_NATIVE_DOUBLE, scalar, H5P_DEFAULT, H5P_DEFAULT), "attribute");
    check(H5Awrite(a, H5T_NATIVE_DOUBLE, &v), "attribute");
    H5Aclose(a);
    H5Sclose(scalar);
  }

  herr_t close() {
    herr_t r = 0;
    for (Dataset& d : sets_) {
      if (d.id >= 0 && H5Dclose(d.id) < 0) r = -1;
      d.id = -1;
    }
    if (file_ >= 0 && H5Fclose(file_) < 0) r = -1;
    file_ = -1;
    return r;
  }

  PartialPath name_;  // agents.h5 and its temporary (sim/partial_path.hpp)
  const fs::path& path_;
  const fs::path& partial_;
  fs::path xmf_;
  hsize_t n_;
  hid_t file_ = -1;
  std::vector<Dataset> sets_;  // t, step, the 14 columns of agents.csv; then the estimates (output.estimates)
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

}  // namespace

std::string trajectory_file_name(const SceneParams& p) { return p.output.format == OutputFormat::kHdf5 ? "agents.h5" : "agents.csv"; }

std::unique_ptr<TrajectoryWriter> make_trajectory_writer(const SceneParams& p, std::size_t agents, const fs::path& dir,
                                                         std::optional<std::uint64_t> resume_at) {
  if (p.output.format == OutputFormat::kHdf5) {
    // Frames the run writes: every output.every control substeps, and t = 0.
    const double substeps = std::round(p.scene.duration / p.scene.dt) * static_cast<double>(p.scene.substeps);
    const double frames = std::floor(substeps / static_cast<double>(p.output.every)) + 1.0;
    const auto expected = static_cast<std::uint64_t>(std::min(frames, 1e12));
    return std::make_unique<Hdf5Trajectory>(dir, agents, static_cast<int>(p.output.deflate), p.output.estimates, expected,
                                            resume_at);
  }
  return std::make_unique<CsvTrajectory>(dir, p.output.estimates, resume_at);
}

}  // namespace shoal::sim
