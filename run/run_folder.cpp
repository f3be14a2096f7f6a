#include "run/run_folder.hpp"

#include "core/folder_lock.hpp"

#include <sys/statvfs.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <memory>
#include <set>

#include "core/output.hpp"
#include "core/sha256.hpp"
#include "io/checkpoint.hpp"
#include "io/trajectory_writer.hpp"
#include "sim/memory_estimate.hpp"
#include "sim/output_schema.hpp"

namespace shoal::sim {

namespace fs = std::filesystem;

namespace {

// Names shoal writes into a run folder itself, whether or not a run.json lists them (a run killed
// before its record was written leaves these and their .partial files).
const std::set<std::string>& own_names() {
  static const std::set<std::string> names = {"agents.csv",
                                              "agents.h5",
                                              "agents.xmf",
                                              "metrics.csv",
                                              "predator.csv",
                                              std::string(kRunRecordName),
                                              std::string(kCheckpointName),
                                              "agents.h5.rebuild"};  // a resume's copy of a killed run's agents.h5
  return names;
}

bool inside(const fs::path& dir, const fs::path& p) {
  const fs::path rel = p.lexically_normal().lexically_relative(dir.lexically_normal());
  return !rel.empty() && *rel.begin() != ".." && rel.is_relative();
}

}  // namespace

std::vector<OutputFile> recorded_files(const fs::path& dir) {
  std::vector<OutputFile> out;
  std::ifstream in(dir / kRunRecordName);
  if (!in) return out;
  const nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
  if (j.is_discarded() || !j.contains("files") || !j["files"].is_array()) return out;
  for (const nlohmann::json& e : j["files"]) {
    if (!e.is_object() || !e.contains("name") || !e["name"].is_string()) continue;
    const fs::path name = e["name"].get<std::string>();
    out.push_back({name.is_absolute() ? name : dir / name, e.value("role", std::string())});
  }
  return out;
}

std::vector<std::string> prepare_output_dir(const fs::path& dir, bool force) {
  std::error_code ec;
  std::vector<std::string> notes;
  if (fs::exists(dir, ec)) {
    if (!fs::is_directory(dir, ec)) throw OutputError(dir.string() + ": exists and is not a folder");
    // The folder's lock file (core/folder_lock.hpp, held by this process) is not a result.
    bool holds_files = false;
    for (const fs::directory_entry& e : fs::directory_iterator(dir, ec))
      holds_files = holds_files || e.path().filename() != kLockName;
    if (holds_files) {
      if (!force)
        throw OutputError(dir.string() + ": folder exists and is not empty (use --force to overwrite its results)");
      // Only what a shoal run wrote here goes: the files its record lists (inside this folder),
      // the checkpoint and shoal's own names, each with its temporary.
      std::set<fs::path> doomed;
      for (const OutputFile& f : recorded_files(dir))
        if (inside(dir, f.path)) doomed.insert(f.path.lexically_normal());
      for (const std::string& n : own_names()) doomed.insert(dir / n);
      for (const fs::path& p : std::set<fs::path>(doomed)) doomed.insert(partial_name(p));
      std::vector<std::string> left;
      for (const fs::directory_entry& e : fs::directory_iterator(dir, ec)) {
        const fs::path p = e.path().lexically_normal();
        if (e.path().filename() == kLockName) continue;
        if (doomed.count(p) && !e.is_directory(ec)) {
          fs::remove(p, ec);
          if (ec) throw OutputError(p.string() + ": cannot remove the previous run's file: " + ec.message());
        } else {
          left.push_back(e.path().filename().string());
        }
      }
      if (!left.empty()) {
        std::string n = "--force: left " + std::to_string(left.size()) + " file(s) no shoal run recorded here:";
        for (std::size_t i = 0; i < left.size() && i < 8; ++i) n += " " + left[i];
        if (left.size() > 8) n += " ...";
        notes.push_back(n);
      }
    }
  } else {
    fs::create_directories(dir, ec);
    if (ec) throw OutputError(dir.string() + ": cannot create output folder: " + ec.message());
  }
  if (::access(dir.c_str(), W_OK) != 0)
    throw OutputError(dir.string() + ": output folder is not writable: " + std::strerror(errno));
  return notes;
}

nlohmann::ordered_json file_entry(const fs::path& dir, const OutputFile& f) {
  nlohmann::ordered_json e;
  e["name"] = inside(dir, f.path) ? f.path.lexically_normal().lexically_relative(dir.lexically_normal()).string()
                                  : fs::absolute(f.path).lexically_normal().string();
  e["role"] = f.role;
  std::error_code ec;
  e["bytes"] = static_cast<std::uint64_t>(fs::file_size(f.path, ec));
  e["sha256"] = file_sha256(f.path);
  return e;
}

namespace {

nlohmann::ordered_json column_entry(const OutputColumn& c) {
  nlohmann::ordered_json e;
  e["name"] = c.name;
  e["type"] = value_type_name(c.type);
  e["unit"] = c.unit;
  e["description"] = c.description;
  return e;
}

template <class Columns>
nlohmann::ordered_json columns_entry(const Columns& columns) {
  nlohmann::ordered_json list = nlohmann::ordered_json::array();
  for (const auto& c : columns) list.push_back(column_entry(c));
  return list;
}

}  // namespace

nlohmann::ordered_json output_schema_record() {
  nlohmann::ordered_json agents = nlohmann::ordered_json::array();
  for (const AgentColumn& c : kAgentColumns) {
    nlohmann::ordered_json e = column_entry(c);
    // How agents.h5 stores it: /name (frames), /name (frames, agents) or /id (agents).
    e["hdf5"] = c.source == RowSource::kStep || c.source == RowSource::kTime ? "frame"
                : c.source == RowSource::kId                                 ? "id"
                                                                             : "agent";
    if (c.estimate) e["only_with"] = "output.estimates";
    if (!c.legend.empty()) e["legend"] = c.legend;
    agents.push_back(e);
  }
  nlohmann::ordered_json s;
  s["agents"] = agents;
  s["predator"] = columns_entry(kPredatorColumns);
  s["metrics"] = columns_entry(kMetricsColumns);
  return s;
}

void write_run_record(const fs::path& dir, nlohmann::ordered_json record, const std::vector<OutputFile>& files) {
  record["schema"] = output_schema_record();
  nlohmann::ordered_json list = nlohmann::ordered_json::array();
  std::set<fs::path> seen;
  for (const OutputFile& f : files) {
    std::error_code ec;
    if (!fs::is_regular_file(f.path, ec) || !seen.insert(fs::absolute(f.path).lexically_normal()).second) continue;
    list.push_back(file_entry(dir, f));
  }
  record["files"] = list;
  write_file_atomic(dir / kRunRecordName, record.dump(2) + "\n");
}

void check_disk_space(const Scene& scene, const std::filesystem::path& dir) {
  // Every output, not only the trajectory (docs/robustness.md, "Scene validation").
  const OutputBytes o = estimated_output_bytes(scene.params);
  const std::uint64_t need = o.total();
  struct statvfs fs {};
  if (need == 0 || ::statvfs(dir.c_str(), &fs) != 0) return;
  const std::uint64_t free = static_cast<std::uint64_t>(fs.f_bavail) * fs.f_frsize;
  if (need > free) {
    auto mib = [](std::uint64_t b) { return std::to_string(b >> 20) + " MiB"; };
    std::string parts =
        scene.params.output.agents ? trajectory_file_name(scene.params) + " " + mib(o.trajectory) + ", " : "";
    parts += "metrics.csv " + mib(o.metrics);
    if (o.predator) parts += ", predator.csv " + mib(o.predator);
    parts += ", checkpoints " + mib(o.checkpoint);
    throw OutputError(dir.string() + ": the outputs would need about " + mib(need) + " (" + parts + "), the disk has " +
                      mib(free) + " free (shorten scene.duration, raise output.every, set output.format = \"hdf5\" " +
                      "or output.agents = false)");
  }
}

}  // namespace shoal::sim
