#pragma once
// Reading a stored trajectory back (agents.csv or agents.h5, as trajectory_writer.cpp writes
// them) frame by frame: what `shoal plot` and `shoal render` replay without simulating. The
// columns are the output schema's (sim/output_schema.hpp).
#include <cstdint>
#include <filesystem>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "sim/trajectory_frame.hpp"

namespace shoal::sim {

/// A stored trajectory that cannot be read; the message names the file and the cause.
class TrajectoryError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Reads one trajectory file front to back; rewind() starts again.
class TrajectoryReader {
 public:
  virtual ~TrajectoryReader() = default;
  /// Fills `f` with the next frame; false after the last. Throws TrajectoryError.
  virtual bool next(TrajectoryFrame& f) = 0;
  /// Back to the first frame.
  virtual void rewind() = 0;
  /// Frames in the file (a CSV is scanned once to count them).
  virtual std::uint64_t frames() = 0;
  /// The file read.
  virtual const std::filesystem::path& path() const = 0;
};

/// The trajectory of a run folder: agents.h5 if present, else agents.csv. Throws TrajectoryError
/// when neither exists or the file is not one shoal wrote.
std::unique_ptr<TrajectoryReader> open_trajectory(const std::filesystem::path& run_dir);

/// Whether `run_dir` holds a trajectory file.
bool has_trajectory(const std::filesystem::path& run_dir);

}  // namespace shoal::sim
