// The trajectory file a scene asks for (agents.csv or agents.h5): its name and its writer. The
// writers: io/csv_rows.cpp (agents.csv) and io/hdf5_trajectory.hpp (agents.h5); the resume
// verifier of agents.h5: io/hdf5_verify.cpp.
#include "io/trajectory_writer.hpp"

#include <algorithm>
#include <cmath>

#include "io/csv_rows.hpp"
#include "io/hdf5_trajectory.hpp"

namespace shoal::sim {

namespace fs = std::filesystem;

std::string trajectory_file_name(const SceneParams& p) {
  return p.output.format == OutputFormat::kHdf5 ? "agents.h5" : "agents.csv";
}

std::unique_ptr<TrajectoryWriter> make_trajectory_writer(const Scene& scene, std::size_t agents, const fs::path& dir,
                                                         const TrajectoryResume* resume, const std::string& run_id) {
  const SceneParams& p = scene.params;
  if (p.output.format == OutputFormat::kHdf5) {
    // Frames the run writes: every output.every control substeps, and t = 0.
    const double substeps = static_cast<double>(navigation_steps(p)) * static_cast<double>(p.scene.substeps);
    const double frames = std::floor(substeps / static_cast<double>(p.output.every)) + 1.0;
    const auto expected = static_cast<std::uint64_t>(std::min(frames, 1e12));
    return std::make_unique<Hdf5Trajectory>(scene, dir, agents, static_cast<int>(p.output.deflate), p.output.estimates,
                                            expected, resume, run_id);
  }
  return make_csv_trajectory(dir, p.output.estimates, resume);
}

}  // namespace shoal::sim
