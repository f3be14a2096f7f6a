#include "sim/trajectory_writer.hpp"

#include <hdf5.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cstring>
#include <vector>

#include "kernels/unicycle.hpp"
#include "sim/output.hpp"
#include "sim/simulation.hpp"

namespace shoal::sim {

namespace fs = std::filesystem;

namespace {

// agents.csv: one row per agent per frame.
class CsvTrajectory final : public TrajectoryWriter {
 public:
  CsvTrajectory(const fs::path& dir, std::optional<std::uint64_t> resume_at) {
    if (resume_at) w_.emplace(dir / "agents.csv", *resume_at);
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
  std::optional<CsvWriter> w_;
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
  bool per_agent;  // shape (frames, agents), else (frames)
  hid_t type;      // H5T_NATIVE_DOUBLE, H5T_NATIVE_INT64 or H5T_NATIVE_UINT8
  hid_t id = -1;
};

// agents.h5: datasets /t and /step of shape (frames), and one (frames, agents) dataset per column,
// chunked one frame by up to 65536 agents, shuffled and deflated.
class Hdf5Trajectory final : public TrajectoryWriter {
 public:
  Hdf5Trajectory(const fs::path& dir, std::size_t agents, int deflate, std::optional<std::uint64_t> resume_at)
      : path_(dir / "agents.h5"), partial_(path_.string() + ".partial"), n_(agents) {
    // No library shutdown at exit: after a failed write (full disk) HDF5 1.10 keeps the file it
    // could not close in its table and crashes closing it again at exit. Every file is closed here.
    H5dont_atexit();
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);  // errors become OutputError, not stderr noise
    const hid_t f64 = H5T_NATIVE_DOUBLE, i64 = H5T_NATIVE_INT64, u8 = H5T_NATIVE_UINT8;
    sets_ = {{{"t", "s", false, f64},         {"step", "1", false, i64},    {"x", "m", true, f64},
              {"y", "m", true, f64},          {"theta", "rad", true, f64},  {"u1", "m/s", true, f64},
              {"u2", "rad/s", true, f64},     {"xd", "m", true, f64},       {"yd", "m", true, f64},
              {"thetad", "rad", true, f64},   {"vd", "m/s", true, f64},     {"wd", "rad/s", true, f64},
              {"zx", "m", true, f64},         {"zy", "m", true, f64},       {"ztheta", "rad", true, f64},
              {"mode", "0 forage, 1 evade, 2 captured", true, u8}}};
    if (resume_at) {
      reopen(*resume_at);
    } else {
      create(deflate);
    }
    row_.resize(n_);
  }
  ~Hdf5Trajectory() override {
    close();
    if (!committed_ && !keep_partial_) {
      std::error_code ec;
      fs::remove(partial_, ec);
    }
  }

  void write(const Simulation& sim) override {
    const FleetState& s = sim.state();
    const hsize_t f = frames_;
    for (Dataset& d : sets_) {
      const hsize_t dims[2] = {f + 1, n_};
      check(H5Dset_extent(d.id, dims), "extend");
    }
    const double t = sim.time();
    const std::int64_t step = sim.step_index();
    write_row(sets_[0], &t);
    write_row(sets_[1], &step);
    const std::array<const Column<double>*, 10> cols = {&s.x, &s.y, &s.theta, &s.u1, &s.u2,
                                                        &s.xd, &s.yd, &s.thetad, &s.vd, &s.wd};
    for (std::size_t c = 0; c < cols.size(); ++c) write_row(sets_[2 + c], cols[c]->data());
    std::vector<double> zy(n_), zt(n_);
    for (std::size_t i = 0; i < n_; ++i) {
      const kernels::TrackingError e =
          kernels::tracking_error({s.x[i], s.y[i], s.theta[i]}, s.xd[i], s.yd[i], s.thetad[i]);
      row_[i] = e.zx;
      zy[i] = e.zy;
      zt[i] = e.ztheta;
    }
    write_row(sets_[12], row_.data());
    write_row(sets_[13], zy.data());
    write_row(sets_[14], zt.data());
    write_row(sets_[15], s.mode.data());
    ++frames_;
  }
  std::uint64_t position() const override { return frames_; }
  void truncate(std::uint64_t frames) override {
    for (Dataset& d : sets_) {
      const hsize_t dims[2] = {frames, n_};
      check(H5Dset_extent(d.id, dims), "truncate");
    }
    frames_ = frames;
  }
  void sync() override { check(H5Fflush(file_, H5F_SCOPE_GLOBAL), "flush"); }
  void commit() override {
    sync();
    if (close() < 0) fail("close");
    std::error_code ec;
    fs::rename(partial_, path_, ec);
    if (ec) throw OutputError(path_.string() + ": cannot rename into place: " + ec.message());
    committed_ = true;
  }
  void keep_partial_on_discard() override { keep_partial_ = true; }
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

  void create(int deflate) {
    file_ = H5Fcreate(partial_.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
    if (file_ < 0) throw OutputError(path_.string() + ": cannot create file: " + hdf5_reason());
    for (Dataset& d : sets_) {
      const int rank = d.per_agent ? 2 : 1;
      const hsize_t dims[2] = {0, n_}, maxdims[2] = {H5S_UNLIMITED, n_};
      // One frame per chunk for the per-agent columns (a frame is written at once); 1024 frames
      // per chunk for /t and /step.
      const hsize_t chunk[2] = {d.per_agent ? hsize_t{1} : hsize_t{1024}, std::min<hsize_t>(n_, 65536)};
      const hid_t space = checked(H5Screate_simple(rank, dims, maxdims), "dataspace");
      const hid_t dcpl = checked(H5Pcreate(H5P_DATASET_CREATE), "property list");
      check(H5Pset_chunk(dcpl, rank, chunk), "chunking");
      if (deflate > 0) {
        check(H5Pset_shuffle(dcpl), "shuffle");
        check(H5Pset_deflate(dcpl, static_cast<unsigned>(deflate)), "deflate");
      }
      d.id = H5Dcreate2(file_, d.name, d.type, space, H5P_DEFAULT, dcpl, H5P_DEFAULT);
      H5Pclose(dcpl);
      H5Sclose(space);
      checked(d.id, "dataset creation");
      attribute(d.id, "units", d.units);
    }
    attribute(file_, "layout", "shoal agents.h5 v1: /t, /step (frames); /<column> (frames, agents)");
    const std::int64_t agents = static_cast<std::int64_t>(n_);
    const hid_t scalar = checked(H5Screate(H5S_SCALAR), "dataspace");
    const hid_t a = checked(H5Acreate2(file_, "agents", H5T_NATIVE_INT64, scalar, H5P_DEFAULT, H5P_DEFAULT), "attribute");
    check(H5Awrite(a, H5T_NATIVE_INT64, &agents), "attribute");
    H5Aclose(a);
    H5Sclose(scalar);
  }

  void reopen(std::uint64_t frames) {
    std::error_code ec;
    if (!fs::exists(partial_, ec)) {
      if (!fs::exists(path_, ec)) throw OutputError(path_.string() + ": cannot resume: the file is missing");
      fs::rename(path_, partial_, ec);
      if (ec) throw OutputError(path_.string() + ": cannot resume: cannot rename to .partial: " + ec.message());
    }
    keep_partial_ = true;
    file_ = H5Fopen(partial_.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
    if (file_ < 0) throw OutputError(partial_.string() + ": cannot resume: not a readable HDF5 file: " + hdf5_reason());
    for (Dataset& d : sets_) {
      d.id = H5Dopen2(file_, d.name, H5P_DEFAULT);
      if (d.id < 0) throw OutputError(partial_.string() + ": cannot resume: no dataset /" + d.name);
      const hid_t space = H5Dget_space(d.id);
      hsize_t dims[2] = {0, 0};
      const int rank = H5Sget_simple_extent_dims(space, dims, nullptr);
      H5Sclose(space);
      if (rank != (d.per_agent ? 2 : 1) || (d.per_agent && dims[1] != n_) || dims[0] < frames)
        throw OutputError(partial_.string() + ": cannot resume: /" + d.name + " has the wrong shape");
    }
    frames_ = frames;
    truncate(frames);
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

  void write_row(Dataset& d, const void* data) {
    const hid_t file_space = checked(H5Dget_space(d.id), "dataspace");
    const hsize_t start[2] = {frames_, 0}, count[2] = {1, d.per_agent ? n_ : 1};
    herr_t r = H5Sselect_hyperslab(file_space, H5S_SELECT_SET, start, nullptr, count, nullptr);
    const hsize_t mem_dims[1] = {count[1]};
    const hid_t mem = H5Screate_simple(1, mem_dims, nullptr);
    if (r >= 0 && mem >= 0) r = H5Dwrite(d.id, d.type, mem, file_space, H5P_DEFAULT, data);
    // Every HDF5 call clears the error stack: take the reason before closing the dataspaces.
    const std::string why = r < 0 || mem < 0 ? hdf5_reason() : std::string();
    if (mem >= 0) H5Sclose(mem);
    H5Sclose(file_space);
    if (!why.empty()) throw OutputError(path_.string() + ": HDF5 write failed: " + why);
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

  fs::path path_, partial_;
  hsize_t n_;
  hid_t file_ = -1;
  std::array<Dataset, 16> sets_;
  std::uint64_t frames_ = 0;
  std::vector<double> row_;
  bool committed_ = false, keep_partial_ = false;
};

}  // namespace

std::string trajectory_file_name(const SceneParams& p) { return p.output.format == OutputFormat::kHdf5 ? "agents.h5" : "agents.csv"; }

std::unique_ptr<TrajectoryWriter> make_trajectory_writer(const SceneParams& p, std::size_t agents, const fs::path& dir,
                                                         std::optional<std::uint64_t> resume_at) {
  if (p.output.format == OutputFormat::kHdf5)
    return std::make_unique<Hdf5Trajectory>(dir, agents, static_cast<int>(p.output.deflate), resume_at);
  return std::make_unique<CsvTrajectory>(dir, resume_at);
}

}  // namespace shoal::sim
