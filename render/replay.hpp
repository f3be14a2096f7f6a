#pragma once
// Pictures of a finished run from what it stored, without simulating: `shoal plot DIR` redraws
// its plots, `shoal render DIR --video out.mp4` renders its trajectory (agents.csv or agents.h5,
// predator.csv, metrics.csv) again, with any camera and colouring, as often as wanted.
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "scene/scene.hpp"

namespace shoal::render {

/// The resolved scene parameters a run recorded in DIR/run.json. Throws sim::SceneError (no or
/// unreadable run.json, a parameter this build does not know or accept).
sim::SceneParams run_parameters(const std::filesystem::path& run_dir);

/// Redraws the plots of the run in `run_dir` (as `shoal run` writes them, from agents.csv or
/// agents.h5 and metrics.csv); returns the files written. Throws sim::SceneError or RenderError.
std::vector<std::filesystem::path> replot_run(const std::filesystem::path& run_dir);

/// How to render a stored run again.
struct ReplayOptions {
  std::filesystem::path mp4;         ///< video to write ("" = none)
  std::filesystem::path frames_dir;  ///< PNG frames to write ("" = none)
  std::string camera;                ///< "" = the run's video.camera, else fixed | fit | follow | action
  std::string color_by;              ///< "" = the run's video.color_by, else a video.color_by choice
  std::string draw;                  ///< "" = the run's video.draw, else auto | points | density
  bool force = false;                ///< replace an existing mp4
};

/// Renders every stored frame of the run in `run_dir` (one video frame per trajectory row set);
/// returns the frames written. Throws sim::SceneError for bad options or a run without a
/// trajectory, RenderError / sim::TrajectoryError for failures on the way.
std::int64_t render_run(const std::filesystem::path& run_dir, const ReplayOptions& options);

}  // namespace shoal::render
