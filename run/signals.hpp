#pragma once
// The stop signals of a run (docs/robustness.md): the first SIGINT/SIGTERM asks the run loop to
// stop at the next navigation-step boundary, a second one is absorbed, a third one (or a stop that
// takes too long) aborts and records "aborted" in run.json with async-signal-safe calls only.
#include <filesystem>
#include <string>

namespace shoal::sim {

/// Installs the SIGINT/SIGTERM handlers: the first signal asks the run loop to stop at the next
/// navigation-step boundary, a second one is absorbed, a third one (or a stop that takes longer
/// than SHOAL_STOP_TIMEOUT seconds, default 300) aborts and records "aborted" in run.json;
/// SIGXFSZ is ignored so that a file-size limit is a write error naming the file.
void install_stop_handlers();
/// The signal that asked the run to stop, or 0.
int stop_signal();

/// The output folder an aborted stop records itself in (run.json, "status": "aborted"); set
/// before the run starts.
void set_stop_record_dir(const std::filesystem::path& dir);
/// The run id an aborted stop records (set when the run starts).
void set_stop_record_run_id(const std::string& run_id);
/// Asks the run to stop as if `signal` had arrived (tests; 0 clears the request).
void request_stop(int signal);

}  // namespace shoal::sim
