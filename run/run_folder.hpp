#pragma once
// A run's output folder and its record, run.json: the one place run.json is written, listing
// every file the run wrote (name, bytes, SHA-256), which is also what `--force` removes before a
// new run and what a resume replaces.
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/sha256.hpp"
#include "run/run_outputs.hpp"

namespace shoal::sim {

/// The record file of a run folder.
inline constexpr std::string_view kRunRecordName = "run.json";

/// Makes `dir` ready for a new run's outputs: created if missing; a folder holding files is
/// refused unless `force`, which removes what its run.json lists, the checkpoint and shoal's own
/// output names (and their .partial files) and leaves every other file alone. Returns one note
/// per kind of thing left behind (empty when none). Throws OutputError with one line.
std::vector<std::string> prepare_output_dir(const std::filesystem::path& dir, bool force);

/// Refuses a new run whose outputs (every one, estimated by sim::estimated_output_bytes) would not
/// fit in the free space of `dir`'s disk: throws OutputError with one line naming each share.
void check_disk_space(const Scene& scene, const std::filesystem::path& dir);

/// The files listed in a folder's run.json (absolute, or relative to `dir` resolved), with
/// their roles; empty when there is no readable run.json.
std::vector<OutputFile> recorded_files(const std::filesystem::path& dir);

/// One file of run.json's list: name (relative to the folder when inside it), role, bytes, SHA-256.
nlohmann::ordered_json file_entry(const std::filesystem::path& dir, const OutputFile& f);

/// run.json's "schema" block: the columns of agents.csv / agents.h5, predator.csv and
/// metrics.csv (name, type, unit, description; for agents also how agents.h5 stores each, the
/// output.estimates columns and the mode legend), from the output schema (sim/output_schema.hpp).
/// The Python reader (python/shoal/run.py) loads a run by it.
nlohmann::ordered_json output_schema_record();

/// Writes `record` as dir/run.json (atomically) after adding "schema" (output_schema_record) and
/// "files": every entry of `files` that exists, as file_entry() describes it.
void write_run_record(const std::filesystem::path& dir, nlohmann::ordered_json record,
                      const std::vector<OutputFile>& files);

}  // namespace shoal::sim
