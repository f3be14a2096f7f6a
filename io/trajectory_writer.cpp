#include "io/trajectory_writer.hpp"

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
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
#include <functional>
#include <limits>
#include <span>
#include <vector>

#include "core/input_file.hpp"
#include "core/output.hpp"
#include "core/sha256.hpp"
#include "io/checkpoint.hpp"
#include "kernels/unicycle.hpp"
#include "scene/scene_schema.hpp"
#include "shoal/version.hpp"
#include "sim/row_snapshot.hpp"

namespace shoal::sim {

namespace fs = std::filesystem;

namespace {

// agents.csv: one row per agent per frame.
class CsvTrajectory final : public TrajectoryWriter {
 public:
  CsvTrajectory(const fs::path& dir, bool estimates, const TrajectoryResume* resume) : estimates_(estimates) {
    if (resume)
      w_.emplace(dir / "agents.csv", resume->position, resume->prefix ? &*resume->prefix : nullptr);
    else if (estimates)
      w_.emplace(dir / "agents.csv", std::string(kAgentsHeader) + std::string(kEstimateColumns));
    else
      w_.emplace(dir / "agents.csv", kAgentsHeader);
  }
  void write(const RowSnapshot& r) override {
    using R = RowSnapshot;
    const auto& c = r.col;
    for (std::size_t i = 0; i < r.n; ++i) {
      const kernels::TrackingError e = kernels::tracking_error({c[R::kX][i], c[R::kY][i], c[R::kTheta][i]},
                                                               c[R::kXd][i], c[R::kYd][i], c[R::kThetad][i]);
      *w_ << r.step << r.t << static_cast<std::int64_t>(i);
      for (std::size_t k = R::kX; k < R::kPlainColumns; ++k) *w_ << c[k][i];
      *w_ << e.zx << e.zy << e.ztheta << static_cast<std::int64_t>(r.mode[i]);
      if (estimates_)
        for (std::size_t k = R::kWfX; k < R::kColumns; ++k) *w_ << estimate(c[k], i);
      w_->end_row();
    }
  }
  std::uint64_t position() const override { return w_->size(); }
  void truncate(std::uint64_t p) override { w_->truncate(p); }
  void sync() override { w_->sync(); }
  void commit() override { w_->commit(); }
  void keep_partial_on_discard() override { w_->keep_partial_on_discard(); }
  std::string name() const override { return "agents.csv"; }
  std::string digest() override { return w_->sha256(); }

 private:
  // A navigation column's value; NaN (an empty field) when navigation is off and it is not sized.
  static double estimate(std::span<const double> c, std::size_t i) {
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

// The frame chain of agents.h5 (see verify_hdf5_trajectory): the state is 32 bytes, so a child
// process that verified a file can hand it back, and a resume goes on from it.
using Chain = std::array<std::uint8_t, 32>;

Chain chain_start() {
  Sha256 h;
  h.update(std::string_view("shoal agents.h5 frames"));
  return h.digest();
}

// The next link: the frame's t and step, then its row of every per-agent dataset, in order.
template <class Row>
Chain chain_next(const Chain& c, double t, std::int64_t step, std::size_t datasets, Row row) {
  Sha256 h;
  h.update(c.data(), c.size());
  h.update(&t, sizeof t);
  h.update(&step, sizeof step);
  for (std::size_t d = 2; d < datasets; ++d) {
    const auto [p, n] = row(d);
    h.update(p, n);
  }
  return h.digest();
}

std::string chain_hex(const Chain& c) { return hex_bytes(c.data(), c.size()); }

bool chain_of_hex(const std::string& hex, Chain& out) {
  if (hex.size() != 64) return false;
  for (std::size_t i = 0; i < 32; ++i) {
    unsigned v = 0;
    for (int k = 0; k < 2; ++k) {
      const char ch = hex[2 * i + static_cast<std::size_t>(k)];
      const int x = ch >= '0' && ch <= '9' ? ch - '0' : ch >= 'a' && ch <= 'f' ? ch - 'a' + 10 : -1;
      if (x < 0) return false;
      v = v * 16 + static_cast<unsigned>(x);
    }
    out[i] = static_cast<std::uint8_t>(v);
  }
  return true;
}

// One dataset of agents.h5.
struct Dataset {
  const char* name;
  const char* units;
  const char* doc;
  bool per_agent;    // shape (frames, agents), else (frames)
  hid_t type;        // H5T_NATIVE_DOUBLE, H5T_NATIVE_INT64 or H5T_NATIVE_UINT8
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
  Hdf5Trajectory(const Scene& scene, const fs::path& dir, std::size_t agents, int deflate, bool estimates,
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
      sets_.push_back(
          {"wp_x", "m", "predator estimate w^p x (4.4); meaningful while the predator is active", true, f64, 8});
      sets_.push_back(
          {"wp_y", "m", "predator estimate w^p y (4.4); meaningful while the predator is active", true, f64, 8});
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
  // The file is closed before name_ removes the temporary (unless committed or kept).
  ~Hdf5Trajectory() override { close(); }

  void write(const RowSnapshot& r) override {
    using R = RowSnapshot;
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);  // per thread: this one is the output thread
    if (!attributes_written_) {
      scene_attributes(*scene_);
      attributes_written_ = true;
    }
    const auto& c = r.col;
    const std::size_t slot = static_cast<std::size_t>(frames_ - row_start_);
    times_[slot] = r.t;
    steps_[slot] = r.step;
    for (std::size_t k = R::kX; k < R::kPlainColumns; ++k) std::memcpy(frame_ptr(2 + k, slot), c[k].data(), n_ * 8);
    auto* zx = reinterpret_cast<double*>(frame_ptr(12, slot));
    auto* zy = reinterpret_cast<double*>(frame_ptr(13, slot));
    auto* zt = reinterpret_cast<double*>(frame_ptr(14, slot));
    for (std::size_t i = 0; i < n_; ++i) {
      const kernels::TrackingError e = kernels::tracking_error({c[R::kX][i], c[R::kY][i], c[R::kTheta][i]},
                                                               c[R::kXd][i], c[R::kYd][i], c[R::kThetad][i]);
      zx[i] = e.zx;
      zy[i] = e.zy;
      zt[i] = e.ztheta;
    }
    std::memcpy(frame_ptr(15, slot), r.mode.data(), n_);
    if (sets_.size() > 16) {
      for (std::size_t k = R::kWfX; k < R::kColumns; ++k) {
        auto* out = reinterpret_cast<double*>(frame_ptr(16 + (k - R::kWfX), slot));
        if (c[k].size() == n_)
          std::memcpy(out, c[k].data(), n_ * 8);
        else
          std::fill(out, out + n_, std::numeric_limits<double>::quiet_NaN());  // navigation off
      }
    }
    end_frame(slot);
  }
  std::uint64_t position() const override { return frames_; }
  void truncate(std::uint64_t frames) override {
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
  std::string digest() override {
    if (!chain_valid_) {
      // Frames [0, row_start_) are in the file in whole chunk rows, the rest in the buffer.
      chain_ = chain_start();
      std::vector<hid_t> ids;
      for (const Dataset& d : sets_) ids.push_back(d.id);
      chain_ = chain_datasets(ids, 0, row_start_, chain_);
      for (std::uint64_t f = row_start_; f < frames_; ++f)
        chain_ = chain_slot(static_cast<std::size_t>(f - row_start_));
      chain_valid_ = true;
    }
    return chain_hex(chain_);
  }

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

  // The chain over the frame in buffer slot `slot`.
  Chain chain_slot(std::size_t slot) {
    return chain_next(chain_, times_[slot], steps_[slot], sets_.size(), [&](std::size_t d) {
      return std::pair<const void*, std::size_t>(frame_ptr(d, slot), n_ * sets_[d].size);
    });
  }

  // The frame in buffer slot `slot` is complete: chain it, count it, write the row when full.
  void end_frame(std::size_t slot) {
    if (chain_valid_) chain_ = chain_slot(slot);
    ++frames_;
    if (frames_ - row_start_ == chunk_frames_) {
      flush_row();
      row_start_ = frames_;
    }
  }

  // Frames [first, first + count) of the datasets `ids` (in sets_ order) of an open file, read in
  // blocks of bounded size and chained on from `c`; `copy` (optional) gets each block too.
  Chain chain_datasets(
      const std::vector<hid_t>& ids, hsize_t first, hsize_t count, Chain c,
      const std::function<void(hsize_t, hsize_t, const std::vector<std::vector<std::uint8_t>>&)>& copy = {}) {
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

  // The chunk layout and filters of an existing file (its /x), whatever the scene says now.
  void adopt_layout(hid_t x, const std::function<CheckpointError(const std::string&)>& refuse) {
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
  // writes into it crash, issue 15 class 2), though a child process has read its first `frames`
  // frames and found them the checkpoint's. Those frames are copied into a fresh file (same
  // layout and filters), which replaces it; the damaged file is only ever read.
  void rebuild(const fs::path& dir, std::uint64_t frames, const Chain& expect) {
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

  // Frame `slot` of the buffered chunk row of per-agent dataset `d`.
  std::uint8_t* frame_ptr(std::size_t d, std::size_t slot) { return rows_[d].data() + slot * n_ * sets_[d].size; }

  void allocate() {
    times_.assign(chunk_frames_, 0.0);
    steps_.assign(chunk_frames_, 0);
    rows_.resize(sets_.size());
    for (std::size_t d = 0; d < sets_.size(); ++d)
      if (sets_[d].per_agent) rows_[d].resize(chunk_frames_ * n_ * sets_[d].size);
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

  void create(const fs::path& at) {
    // Never through a link planted at the .partial name: remove whatever is there (itself, not
    // its target) and create exclusively (HDF5's EXCL is O_CREAT | O_EXCL, which follows no link).
    if (::unlink(at.c_str()) != 0 && errno != ENOENT) {
      const int e = errno;
      throw OutputError(at.string() + ": cannot remove the stale temporary file: " + std::strerror(e));
    }
    file_ = H5Fcreate(at.c_str(), H5F_ACC_EXCL, H5P_DEFAULT, H5P_DEFAULT);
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
    attribute(file_, "run_id", run_id_.empty() ? " " : run_id_.c_str());  // binds it to its checkpoints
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
             (u8 ? "UChar\" Precision=\"1\"" : "Float\" Precision=\"8\"") + " Format=\"HDF\">" + file + ":/" + d.name +
             "</DataItem>\n" + indent + "</DataItem>\n";
    };
    std::string t =
        "   <Grid Name=\"frame \x01\" GridType=\"Uniform\">\n    <Time Value=\"\x02\" />\n"
        "    <Topology TopologyType=\"Polyvertex\" NumberOfElements=\"" +
        n + "\" NodesPerElement=\"1\" />\n    <Geometry GeometryType=\"X_Y_Z\">\n" + slab("     ", sets_[2]) +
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
      const std::string_view ts(tbuf,
                                static_cast<std::size_t>(std::to_chars(tbuf, tbuf + sizeof tbuf, times[f]).ptr - tbuf));
      for (const auto& [text, marker] : pieces) {
        out.write(text);
        if (marker == '\x01')
          out.write(fs);
        else if (marker == '\x02')
          out.write(ts);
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

  const Scene* scene_;  // recorded on the root group with the first frame
  PartialPath name_;    // agents.h5 and its temporary (core/partial_path.hpp)
  const fs::path& path_;
  const fs::path& partial_;
  fs::path xmf_;
  hsize_t n_;
  std::string run_id_;
  Chain chain_ = chain_start();  // over frames [0, frames_), when chain_valid_
  bool chain_valid_ = true;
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

// agents.h5's datasets as the verifier reads them (the order of Hdf5Trajectory::sets_).
struct VerifyColumn {
  const char* name;
  bool per_agent;
  std::size_t size;  // 8: double or int64 (t is double, step int64), 1: uint8
};
constexpr VerifyColumn kVerifyColumns[] = {{"t", false, 8},
                                           {"step", false, 8},
                                           {"x", true, 8},
                                           {"y", true, 8},
                                           {"theta", true, 8},
                                           {"u1", true, 8},
                                           {"u2", true, 8},
                                           {"xd", true, 8},
                                           {"yd", true, 8},
                                           {"thetad", true, 8},
                                           {"vd", true, 8},
                                           {"wd", true, 8},
                                           {"zx", true, 8},
                                           {"zy", true, 8},
                                           {"ztheta", true, 8},
                                           {"mode", true, 1},
                                           // output.estimates: four more
                                           {"wf_x", true, 8},
                                           {"wf_y", true, 8},
                                           {"wp_x", true, 8},
                                           {"wp_y", true, 8}};

// In the child: opens `file` read-only and returns "ok <chain>" or "no <why>".
std::string verify_hdf5_here(const fs::path& file, std::size_t agents, std::uint64_t frames, const std::string& run_id,
                             bool estimates) {
  const std::span<const VerifyColumn> columns(kVerifyColumns, estimates ? 20 : 16);
  H5dont_atexit();
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  const hid_t f = H5Fopen(file.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (f < 0) return "no not a readable HDF5 file: " + hdf5_reason();
  // The run id attribute (a file of another run, or of a shoal before run ids, is refused).
  std::string id;
  if (H5Aexists(f, "run_id") > 0) {
    const hid_t a = H5Aopen(f, "run_id", H5P_DEFAULT);
    const hid_t t = a >= 0 ? H5Aget_type(a) : -1;
    const std::size_t len = t >= 0 ? H5Tget_size(t) : 0;
    if (len > 0 && len < 256) {
      std::string buf(len, '\0');
      if (H5Aread(a, t, buf.data()) >= 0) id = buf.substr(0, buf.find('\0'));
    }
    if (t >= 0) H5Tclose(t);
    if (a >= 0) H5Aclose(a);
  }
  if (id != run_id)
    return id.empty() ? "no it records no run id (not written by this run)"
                      : "no it belongs to run " + id + ", the checkpoint to run " + run_id;
  std::vector<hid_t> ids;
  for (const VerifyColumn& c : columns) {
    const hid_t d = H5Dopen2(f, c.name, H5P_DEFAULT);
    if (d < 0) return std::string("no no dataset /") + c.name;
    ids.push_back(d);
    const hid_t space = H5Dget_space(d);
    hsize_t dims[2] = {0, 0};
    const int rank = H5Sget_simple_extent_dims(space, dims, nullptr);
    H5Sclose(space);
    const hid_t type = H5Dget_type(d);
    const std::size_t size = type >= 0 ? H5Tget_size(type) : 0;
    if (type >= 0) H5Tclose(type);
    if (rank != (c.per_agent ? 2 : 1) || (c.per_agent && dims[1] != agents) || size != c.size)
      return std::string("no /") + c.name + " has the wrong shape or type";
    if (dims[0] < frames)
      return std::string("no /") + c.name + " has " + std::to_string(dims[0]) + " frames, the checkpoint recorded " +
             std::to_string(frames);
  }
  const hsize_t n = agents;
  std::size_t frame_bytes = 16;
  for (const VerifyColumn& c : columns) frame_bytes += c.per_agent ? n * c.size : 0;
  const hsize_t block = std::max<hsize_t>(1, (hsize_t{64} << 20) / frame_bytes);
  std::vector<std::vector<std::uint8_t>> buf(ids.size());
  Chain chain = chain_start();
  for (hsize_t f0 = 0; f0 < frames; f0 += block) {
    const hsize_t k = std::min<hsize_t>(block, frames - f0);
    for (std::size_t d = 0; d < ids.size(); ++d) {
      const VerifyColumn& c = columns[d];
      buf[d].resize(static_cast<std::size_t>(k * (c.per_agent ? n : 1)) * c.size);
      const hid_t file_space = H5Dget_space(ids[d]);
      const hsize_t start[2] = {f0, 0}, cnt[2] = {k, n};
      herr_t r = H5Sselect_hyperslab(file_space, H5S_SELECT_SET, start, nullptr, cnt, nullptr);
      const hid_t mem = H5Screate_simple(c.per_agent ? 2 : 1, cnt, nullptr);
      const hid_t type = c.size == 1 ? H5T_NATIVE_UINT8 : d == 1 ? H5T_NATIVE_INT64 : H5T_NATIVE_DOUBLE;
      if (r >= 0 && mem >= 0 && !buf[d].empty()) r = H5Dread(ids[d], type, mem, file_space, H5P_DEFAULT, buf[d].data());
      if (mem >= 0) H5Sclose(mem);
      H5Sclose(file_space);
      if (r < 0 || mem < 0) return std::string("no /") + c.name + " cannot be read: " + hdf5_reason();
    }
    for (hsize_t i = 0; i < k; ++i) {
      double t;
      std::int64_t step;
      std::memcpy(&t, buf[0].data() + i * 8, 8);
      std::memcpy(&step, buf[1].data() + i * 8, 8);
      chain = chain_next(chain, t, step, ids.size(), [&](std::size_t d) {
        const std::size_t row = static_cast<std::size_t>(n) * columns[d].size;
        return std::pair<const void*, std::size_t>(buf[d].data() + i * row, row);
      });
    }
  }
  for (const hid_t d : ids) H5Dclose(d);
  H5Fclose(f);
  return "ok " + chain_hex(chain);
}

}  // namespace

std::string verify_hdf5_trajectory(const fs::path& file, std::size_t agents, std::uint64_t frames,
                                   const std::string& run_id, const std::string& chain, bool estimates) {
  const std::string refused = "; not resumed, the folder is left as it was";
  int fds[2];
  if (::pipe2(fds, O_CLOEXEC) != 0) {
    const int e = errno;
    throw OutputError(file.string() + ": cannot check it: pipe: " + std::strerror(e));
  }
  const pid_t pid = ::fork();
  if (pid < 0) {
    const int e = errno;
    ::close(fds[0]);
    ::close(fds[1]);
    throw OutputError(file.string() + ": cannot check it: fork: " + std::strerror(e));
  }
  if (pid == 0) {
    ::close(fds[0]);
    ::signal(SIGALRM, SIG_DFL);
    ::alarm(900);  // damaged metadata that makes the library loop forever ends here
    std::string msg;
    try {
      msg = verify_hdf5_here(file, agents, frames, run_id, estimates);
    } catch (const std::exception& e) {
      msg = std::string("no ") + e.what();
    } catch (...) {
      msg = "no unknown error";
    }
    const char* p = msg.data();
    std::size_t left = msg.size();
    while (left > 0) {
      const ssize_t w = ::write(fds[1], p, left);
      if (w <= 0) break;
      p += w;
      left -= static_cast<std::size_t>(w);
    }
    ::_exit(0);
  }
  ::close(fds[1]);
  std::string msg;
  char buf[4096];
  for (;;) {
    const ssize_t r = ::read(fds[0], buf, sizeof buf);
    if (r < 0 && errno == EINTR) continue;
    if (r <= 0) break;
    msg.append(buf, static_cast<std::size_t>(r));
  }
  ::close(fds[0]);
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  if (WIFSIGNALED(status))
    throw CheckpointError(escape_control(
        file.string() + ": cannot resume: reading it crashed the HDF5 library (signal " +
        std::to_string(WTERMSIG(status)) + "): its metadata was damaged, by a hard kill or by hand" + refused));
  if (msg.rfind("ok ", 0) != 0)
    throw CheckpointError(escape_control(file.string() + ": cannot resume: " +
                                         (msg.size() > 3 ? msg.substr(3) : std::string("its check failed")) + refused));
  const std::string got = msg.substr(3);
  if (got != chain)
    throw CheckpointError(file.string() + ": cannot resume: its first " + std::to_string(frames) +
                          " frames differ from what the checkpoint recorded (a checkpoint of another run, or frames "
                          "damaged after it)" +
                          refused);
  return got;
}

std::string trajectory_file_name(const SceneParams& p) {
  return p.output.format == OutputFormat::kHdf5 ? "agents.h5" : "agents.csv";
}

std::unique_ptr<TrajectoryWriter> make_trajectory_writer(const Scene& scene, std::size_t agents, const fs::path& dir,
                                                         const TrajectoryResume* resume, const std::string& run_id) {
  const SceneParams& p = scene.params;
  if (p.output.format == OutputFormat::kHdf5) {
    // Frames the run writes: every output.every control substeps, and t = 0.
    const double substeps = std::round(p.scene.duration / p.scene.dt) * static_cast<double>(p.scene.substeps);
    const double frames = std::floor(substeps / static_cast<double>(p.output.every)) + 1.0;
    const auto expected = static_cast<std::uint64_t>(std::min(frames, 1e12));
    return std::make_unique<Hdf5Trajectory>(scene, dir, agents, static_cast<int>(p.output.deflate), p.output.estimates,
                                            expected, resume, run_id);
  }
  return std::make_unique<CsvTrajectory>(dir, p.output.estimates, resume);
}

}  // namespace shoal::sim
