#include "io/trajectory_reader.hpp"

#include <hdf5.h>

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <fstream>
#include <limits>
#include <string_view>

#include "io/trajectory_writer.hpp"

namespace shoal::sim {

namespace fs = std::filesystem;

namespace {

// The per-agent double columns of a frame in file order (after step, t, id).
std::array<std::vector<double>*, 13> columns(TrajectoryFrame& f) {
  return {&f.x, &f.y, &f.theta, &f.u1, &f.u2, &f.xd, &f.yd, &f.thetad, &f.vd, &f.wd, &f.zx, &f.zy, &f.ztheta};
}

// The estimate columns output.estimates appends (after mode).
std::array<std::vector<double>*, 4> estimates(TrajectoryFrame& f) { return {&f.wf_x, &f.wf_y, &f.wp_x, &f.wp_y}; }

void clear(TrajectoryFrame& f) {
  for (std::vector<double>* c : columns(f)) c->clear();
  for (std::vector<double>* c : estimates(f)) c->clear();
  f.mode.clear();
}

// agents.csv: rows of one frame are consecutive, agent ids in order.
class CsvTrajectoryReader final : public TrajectoryReader {
 public:
  explicit CsvTrajectoryReader(fs::path path) : path_(std::move(path)) { rewind(); }
  void rewind() override {
    in_ = std::ifstream(path_, std::ios::binary);
    if (!in_) throw TrajectoryError(path_.string() + ": cannot read");
    std::string header;
    if (!std::getline(in_, header)) throw TrajectoryError(path_.string() + ": empty");
    if (!header.empty() && header.back() == '\r') header.pop_back();
    if (header == kAgentsHeader)
      fields_ = 17;
    else if (header == std::string(kAgentsHeader) + std::string(kEstimateColumns))
      fields_ = 21;
    else
      throw TrajectoryError(path_.string() + ": not a shoal agents.csv (header is not " + std::string(kAgentsHeader) +
                            ")");
    line_no_ = 1;
    have_pending_ = read_row();
  }
  bool next(TrajectoryFrame& f) override {
    if (!have_pending_) return false;
    clear(f);
    f.step = static_cast<std::int64_t>(row_[0]);
    f.t = row_[1];
    do {
      if (row_[2] != static_cast<double>(f.size()))
        throw TrajectoryError(path_.string() + ":" + std::to_string(line_no_) + ": agent id " +
                              std::to_string(row_[2]) + " out of order (expected " + std::to_string(f.size()) + ")");
      auto cols = columns(f);
      for (std::size_t c = 0; c < cols.size(); ++c) cols[c]->push_back(row_[3 + c]);
      f.mode.push_back(static_cast<std::uint8_t>(row_[16]));
      if (fields_ > 17) {
        auto est = estimates(f);
        for (std::size_t c = 0; c < est.size(); ++c) est[c]->push_back(row_[17 + c]);
      }
      have_pending_ = read_row();
    } while (have_pending_ && row_[0] == static_cast<double>(f.step) && row_[1] == f.t);
    return true;
  }
  std::uint64_t frames() override {
    if (frames_ == 0) {
      rewind();
      TrajectoryFrame f;
      while (next(f)) ++frames_;
      rewind();
    }
    return frames_;
  }
  const fs::path& path() const override { return path_; }

 private:
  bool read_row() {
    std::string line;
    while (std::getline(in_, line)) {
      ++line_no_;
      if (line.empty()) continue;
      std::size_t field = 0, start = 0;
      while (field < fields_) {
        const std::size_t end = std::min(line.find(',', start), line.size());
        const std::string_view s(line.data() + start, end - start);
        double v = std::numeric_limits<double>::quiet_NaN();
        if (!s.empty() && s != "\r") {
          const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
          if (r.ec != std::errc())
            throw TrajectoryError(path_.string() + ":" + std::to_string(line_no_) + ": not a number");
        }
        row_[field++] = v;
        if (end == line.size()) break;
        start = end + 1;
      }
      if (field != fields_)
        throw TrajectoryError(path_.string() + ":" + std::to_string(line_no_) + ": expected " +
                              std::to_string(fields_) + " fields");
      return true;
    }
    return false;
  }
  fs::path path_;
  std::ifstream in_;
  std::array<double, 21> row_{};
  std::size_t fields_ = 17;  // 21 with the estimate columns
  bool have_pending_ = false;
  std::uint64_t line_no_ = 0, frames_ = 0;
};

// agents.h5: row k of every (frames, agents) dataset.
class Hdf5TrajectoryReader final : public TrajectoryReader {
 public:
  explicit Hdf5TrajectoryReader(fs::path path) : path_(std::move(path)) {
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
    file_ = H5Fopen(path_.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
    if (file_ < 0) throw TrajectoryError(path_.string() + ": not a readable HDF5 file");
    for (std::size_t d = 0; d < kNames.size(); ++d) {
      ids_[d] = H5Dopen2(file_, kNames[d], H5P_DEFAULT);
      if (ids_[d] < 0)
        throw TrajectoryError(path_.string() + ": no dataset /" + kNames[d] + " (not a shoal agents.h5)");
    }
    // The estimates (output.estimates) are optional datasets.
    for (std::size_t e = 0; e < kEstimateNames.size(); ++e) {
      if (H5Lexists(file_, kEstimateNames[e], H5P_DEFAULT) <= 0) break;
      est_ids_[e] = H5Dopen2(file_, kEstimateNames[e], H5P_DEFAULT);
    }
    H5Eclear2(H5E_DEFAULT);
    const hid_t space = H5Dget_space(ids_[2]);
    hsize_t dims[2] = {0, 0};
    const int rank = H5Sget_simple_extent_dims(space, dims, nullptr);
    H5Sclose(space);
    if (rank != 2) throw TrajectoryError(path_.string() + ": /x is not (frames, agents)");
    frames_ = dims[0];
    n_ = dims[1];
  }
  ~Hdf5TrajectoryReader() override {
    for (hid_t id : ids_)
      if (id >= 0) H5Dclose(id);
    for (hid_t id : est_ids_)
      if (id >= 0) H5Dclose(id);
    if (file_ >= 0) H5Fclose(file_);
  }
  void rewind() override { next_ = 0; }
  std::uint64_t frames() override { return frames_; }
  const fs::path& path() const override { return path_; }
  bool next(TrajectoryFrame& f) override {
    if (next_ >= frames_) return false;
    read(0, &f.t, 1, H5T_NATIVE_DOUBLE);
    read(1, &f.step, 1, H5T_NATIVE_INT64);
    auto cols = columns(f);
    for (std::size_t c = 0; c < cols.size(); ++c) {
      cols[c]->resize(n_);
      read(2 + c, cols[c]->data(), n_, H5T_NATIVE_DOUBLE);
    }
    f.mode.resize(n_);
    read(15, f.mode.data(), n_, H5T_NATIVE_UINT8);
    const bool have_estimates = std::all_of(est_ids_.begin(), est_ids_.end(), [](hid_t id) { return id >= 0; });
    auto est = estimates(f);
    for (std::size_t e = 0; e < est.size(); ++e) {
      est[e]->clear();
      if (!have_estimates) continue;
      est[e]->resize(n_);
      read_id(est_ids_[e], kEstimateNames[e], est[e]->data(), n_, H5T_NATIVE_DOUBLE, true);
    }
    ++next_;
    return true;
  }

 private:
  void read(std::size_t d, void* out, hsize_t count, hid_t type) {
    read_id(ids_[d], kNames[d], out, count, type, d >= 2);
  }
  void read_id(hid_t id, const char* name, void* out, hsize_t count, hid_t type, bool) {
    const hid_t space = H5Dget_space(id);
    const hsize_t start[2] = {next_, 0}, cnt[2] = {1, count};
    herr_t r = H5Sselect_hyperslab(space, H5S_SELECT_SET, start, nullptr, cnt, nullptr);
    const hsize_t mem_dims[1] = {count};
    const hid_t mem = H5Screate_simple(1, mem_dims, nullptr);
    if (r >= 0) r = H5Dread(id, type, mem, space, H5P_DEFAULT, out);
    H5Sclose(mem);
    H5Sclose(space);
    if (r < 0) throw TrajectoryError(path_.string() + ": cannot read /" + name + " at frame " + std::to_string(next_));
  }
  static constexpr std::array<const char*, 16> kNames = {"t",  "step",   "x",  "y",  "theta", "u1", "u2",     "xd",
                                                         "yd", "thetad", "vd", "wd", "zx",    "zy", "ztheta", "mode"};
  fs::path path_;
  hid_t file_ = -1;
  std::array<hid_t, 16> ids_{-1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1};
  static constexpr std::array<const char*, 4> kEstimateNames = {"wf_x", "wf_y", "wp_x", "wp_y"};
  std::array<hid_t, 4> est_ids_{-1, -1, -1, -1};
  hsize_t frames_ = 0, n_ = 0, next_ = 0;
};

}  // namespace

bool has_trajectory(const fs::path& run_dir) {
  std::error_code ec;
  return fs::exists(run_dir / "agents.h5", ec) || fs::exists(run_dir / "agents.csv", ec);
}

std::unique_ptr<TrajectoryReader> open_trajectory(const fs::path& run_dir) {
  std::error_code ec;
  if (fs::exists(run_dir / "agents.h5", ec)) return std::make_unique<Hdf5TrajectoryReader>(run_dir / "agents.h5");
  if (fs::exists(run_dir / "agents.csv", ec)) return std::make_unique<CsvTrajectoryReader>(run_dir / "agents.csv");
  throw TrajectoryError(run_dir.string() +
                        ": no agents.csv or agents.h5 (the run was made with output.agents = false)");
}

}  // namespace shoal::sim
