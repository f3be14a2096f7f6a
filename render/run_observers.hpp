#pragma once
// The observers of a run that draw (run/run.hpp's RunObserver): the video recorder (MP4 and/or
// PNG frames) and the plots drawn from the committed CSVs when the run ends. `shoal run` and
// `shoal resume` get them through run_observers, the session's factory (run/session.hpp): the
// session knows the scene and the folder only once it has loaded and prepared them.
#include <filesystem>
#include <memory>
#include <vector>

#include "run/run.hpp"
#include "run/session.hpp"
#include "scene/scene.hpp"

namespace shoal::render {

/// The observers `request` asks for, in the order they are served: the video (when it names an
/// MP4 or a frames folder), then the plots. Throws RenderError (no EGL, no ffmpeg, an unwritable
/// path, bad video keys).
std::vector<std::unique_ptr<sim::RunObserver>> run_observers(const sim::Scene& scene,
                                                             const sim::ObserverRequest& request);

}  // namespace shoal::render
