#pragma once
// Per-agent trajectories: agents.csv for small runs, agents.h5 (HDF5, chunked and compressed) for
// big ones, chosen by output.format. Both are written under a .partial name and renamed when
// complete, can be cut back to an earlier frame (numerical guard) and continued (resume).
// Layouts: docs/robustness.md.
#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <string_view>

#include "sim/scene.hpp"

namespace shoal::sim {

class Simulation;

/// Header line of agents.csv.
inline constexpr std::string_view kAgentsHeader =
    "step,t,id,x,y,theta,u1,u2,xd,yd,thetad,vd,wd,zx,zy,ztheta,mode";
/// The columns output.estimates = true appends to agents.csv (and as datasets to agents.h5): each
/// agent's food estimate w^f_k and predator estimate w^p_k (4.4), m.
inline constexpr std::string_view kEstimateColumns = ",wf_x,wf_y,wp_x,wp_y";

/// Writes one frame (every agent at one instant) at a time.
class TrajectoryWriter {
 public:
  virtual ~TrajectoryWriter() = default;
  /// Appends the simulation's current instant. Throws OutputError naming the file.
  virtual void write(const Simulation& sim) = 0;
  /// Where the file is now: bytes (CSV) or frames (HDF5); what a checkpoint records.
  virtual std::uint64_t position() const = 0;
  /// Cuts the file back to an earlier position().
  virtual void truncate(std::uint64_t position) = 0;
  /// Makes everything written so far durable enough for a checkpoint to refer to it.
  virtual void sync() = 0;
  /// Completes the file and renames it into place.
  virtual void commit() = 0;
  /// A failed run leaves the .partial file for a resume (a checkpoint refers to it).
  virtual void keep_partial_on_discard() = 0;
  /// File name inside the output folder ("agents.csv" or "agents.h5").
  virtual std::string name() const = 0;
};

/// File name output.format implies ("agents.csv" or "agents.h5").
std::string trajectory_file_name(const SceneParams& p);

/// Opens the trajectory writer the scene asks for in `dir`; with `resume_at`, continues the file
/// of an earlier run cut back to that position. Throws OutputError naming the file.
std::unique_ptr<TrajectoryWriter> make_trajectory_writer(const SceneParams& p, std::size_t agents,
                                                         const std::filesystem::path& dir,
                                                         std::optional<std::uint64_t> resume_at);

}  // namespace shoal::sim
