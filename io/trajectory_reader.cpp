#include "io/trajectory_reader.hpp"

#include <hdf5.h>

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <fstream>
#include <limits>
#include <string_view>
#include <vector>

#include "io/hdf5_columns.hpp"
#include "sim/output_schema.hpp"

namespace shoal::sim {

namespace fs = std::filesystem;

namespace {

void clear(TrajectoryFrame& f) {
  for (const AgentColumn& c : kAgentColumns)
    if (c.frame) (f.*c.frame).clear();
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
    if (header == agents_csv_header(false))
      fields_ = agent_columns(false);
    else if (header == agents_csv_header(true))
      fields_ = agent_columns(true);
    else
      throw TrajectoryError(path_.string() + ": not a shoal agents.csv (header is not " + agents_csv_header(false) +
                            ")");
    line_no_ = 1;
    have_pending_ = read_row();
  }
  bool next(TrajectoryFrame& f) override {
    static constexpr std::size_t kStepField = agent_column("step"), kTimeField = agent_column("t"),
                                 kIdField = agent_column("id");
    if (!have_pending_) return false;
    clear(f);
    f.step = static_cast<std::int64_t>(row_[kStepField]);
    f.t = row_[kTimeField];
    do {
      if (row_[kIdField] != static_cast<double>(f.size()))
        throw TrajectoryError(path_.string() + ":" + std::to_string(line_no_) + ": agent id " +
                              std::to_string(row_[kIdField]) + " out of order (expected " + std::to_string(f.size()) +
                              ")");
      for (std::size_t k = 0; k < fields_; ++k) {
        const AgentColumn& c = kAgentColumns[k];
        if (c.frame)
          (f.*c.frame).push_back(row_[k]);
        else if (c.source == RowSource::kMode)
          f.mode.push_back(static_cast<std::uint8_t>(row_[k]));
      }
      have_pending_ = read_row();
    } while (have_pending_ && row_[kStepField] == static_cast<double>(f.step) && row_[kTimeField] == f.t);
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
  std::array<double, kAgentColumns.size()> row_{};
  std::size_t fields_ = agent_columns(false);  // agent_columns(true) with the estimate columns
  bool have_pending_ = false;
  std::uint64_t line_no_ = 0, frames_ = 0;
};

// agents.h5: row k of every (frames, agents) dataset.
class Hdf5TrajectoryReader final : public TrajectoryReader {
 public:
  explicit Hdf5TrajectoryReader(fs::path path) : path_(std::move(path)), sets_(agents_h5_datasets(true)) {
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
    file_ = H5Fopen(path_.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
    if (file_ < 0) throw TrajectoryError(path_.string() + ": not a readable HDF5 file");
    ids_.assign(sets_.size(), -1);
    for (std::size_t d = 0; d < sets_.size(); ++d) {
      if (sets_[d].column->estimate) {
        // The estimates (output.estimates) are optional datasets: all of them or none.
        if (H5Lexists(file_, sets_[d].name(), H5P_DEFAULT) <= 0) break;
      }
      ids_[d] = H5Dopen2(file_, sets_[d].name(), H5P_DEFAULT);
      if (ids_[d] < 0 && !sets_[d].column->estimate)
        throw TrajectoryError(path_.string() + ": no dataset /" + sets_[d].name() + " (not a shoal agents.h5)");
    }
    H5Eclear2(H5E_DEFAULT);
    have_estimates_ = true;
    for (std::size_t d = 0; d < sets_.size(); ++d)
      if (sets_[d].column->estimate && ids_[d] < 0) have_estimates_ = false;
    const hid_t space = H5Dget_space(ids_[2]);  // /x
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
    if (file_ >= 0) H5Fclose(file_);
  }
  void rewind() override { next_ = 0; }
  std::uint64_t frames() override { return frames_; }
  const fs::path& path() const override { return path_; }
  bool next(TrajectoryFrame& f) override {
    if (next_ >= frames_) return false;
    read(0, &f.t, 1);
    read(1, &f.step, 1);
    for (std::size_t d = 2; d < sets_.size(); ++d) {
      const AgentColumn& c = *sets_[d].column;
      if (c.source == RowSource::kMode) {
        f.mode.resize(n_);
        read(d, f.mode.data(), n_);
        continue;
      }
      std::vector<double>& v = f.*c.frame;
      v.clear();
      if (c.estimate && !have_estimates_) continue;
      v.resize(n_);
      read(d, v.data(), n_);
    }
    ++next_;
    return true;
  }

 private:
  void read(std::size_t d, void* out, hsize_t count) {
    const hid_t id = ids_[d];
    const hid_t space = H5Dget_space(id);
    const hsize_t start[2] = {next_, 0}, cnt[2] = {1, count};
    herr_t r = H5Sselect_hyperslab(space, H5S_SELECT_SET, start, nullptr, cnt, nullptr);
    const hsize_t mem_dims[1] = {count};
    const hid_t mem = H5Screate_simple(1, mem_dims, nullptr);
    if (r >= 0) r = H5Dread(id, native_type(sets_[d].column->type), mem, space, H5P_DEFAULT, out);
    H5Sclose(mem);
    H5Sclose(space);
    if (r < 0)
      throw TrajectoryError(path_.string() + ": cannot read /" + sets_[d].name() + " at frame " +
                            std::to_string(next_));
  }
  fs::path path_;
  std::vector<H5Column> sets_;  // agents_h5_datasets, the estimates included
  hid_t file_ = -1;
  std::vector<hid_t> ids_;  // -1: an estimate the file does not hold
  bool have_estimates_ = false;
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
