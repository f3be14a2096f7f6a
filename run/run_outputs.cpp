#include "run/run_outputs.hpp"

#include <fstream>

#include <nlohmann/json.hpp>

#include "core/input_file.hpp"
#include "core/partial_path.hpp"
#include "io/checkpoint.hpp"
#include "io/csv_rows.hpp"
#include "run/run_folder.hpp"
#include "sim/backend.hpp"
#include "sim/output_schema.hpp"

namespace shoal::sim {

namespace {

const std::string kRefused = "; not resumed, the folder is left as it was";

// run.json, when the folder has one, names the run the checkpoint must belong to.
void check_run_id(const std::filesystem::path& dir, const Checkpoint& c) {
  namespace fs = std::filesystem;
  const fs::path record = dir / kRunRecordName;
  std::error_code ec;
  if (!fs::exists(fs::symlink_status(record, ec))) return;  // a hard kill before the first record
  std::ifstream in(record);
  const nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
  if (j.is_discarded() || !j.is_object())
    throw CheckpointError(record.string() + ": not readable as a run record" + kRefused);
  if (!j.contains("run_id") || !j["run_id"].is_string())
    throw CheckpointError(record.string() + ": records no run id, the checkpoint belongs to run " + c.progress.run_id +
                          " (a checkpoint copied from another run?)" + kRefused);
  const std::string id = j["run_id"].get<std::string>();
  if (id != c.progress.run_id)
    throw CheckpointError(escape_control(record.string() + ": records run " + id + ", " + std::string(kCheckpointName) +
                                         " belongs to run " + c.progress.run_id +
                                         " (a checkpoint copied from another run?)" + kRefused));
}

}  // namespace

VerifiedResume check_resume_folder(const Scene& scene, const std::filesystem::path& dir, const Checkpoint& c) {
  namespace fs = std::filesystem;
  const SceneParams& p = scene.params;
  const fs::path ck = dir / kCheckpointName;
  check_run_id(dir, c);
  VerifiedResume out;
  out.checkpoint = &c;
  std::vector<std::string> names;
  if (p.output.agents) names.push_back(trajectory_file_name(p));
  if (p.predator.enabled) names.emplace_back("predator.csv");
  names.emplace_back("metrics.csv");
  if (c.progress.outputs.size() != names.size())
    throw CheckpointError(ck.string() + ": records " + std::to_string(c.progress.outputs.size()) +
                          " outputs, the scene writes " + std::to_string(names.size()) + kRefused);
  for (const std::string& name : names) {
    const OutputState& recorded = c.output_state(ck, name);
    const fs::path final_path = dir / name, temp = partial_name(final_path);
    std::error_code ec;
    const fs::file_status fs_final = fs::symlink_status(final_path, ec), fs_temp = fs::symlink_status(temp, ec);
    const bool have_final = fs::exists(fs_final), have_temp = fs::exists(fs_temp);
    if (have_final && have_temp)
      throw CheckpointError(final_path.string() + ": both it and its .partial exist; remove the stale one" + kRefused);
    if (!have_final && !have_temp) throw CheckpointError(final_path.string() + ": missing" + kRefused);
    const fs::path& f = have_temp ? temp : final_path;
    if (!fs::is_regular_file(have_temp ? fs_temp : fs_final))
      throw CheckpointError(f.string() + ": not a regular file (a link, folder or device)" + kRefused);
    if (name == "agents.h5") {
      out.trajectory.position = recorded.length;
      out.trajectory.chain = verify_hdf5_trajectory(f, static_cast<std::size_t>(scene.agent_count()), recorded.length,
                                                    c.progress.run_id, recorded.sha256, p.output.estimates);
      out.trajectory.rebuild = have_temp;  // never closed: a hard kill
      continue;
    }
    const std::uint64_t have = fs::file_size(f, ec);
    if (ec || have < recorded.length)
      throw CheckpointError(f.string() + ": has " + std::to_string(ec ? 0 : have) + " bytes, the checkpoint " +
                            "recorded " + std::to_string(recorded.length) + kRefused);
    Sha256 prefix;
    try {
      prefix = file_prefix_sha256(f, recorded.length);
    } catch (const OutputError& e) {
      throw CheckpointError(std::string(e.what()) + kRefused);
    }
    if (prefix.hex() != recorded.sha256)
      throw CheckpointError(f.string() + ": its first " + std::to_string(recorded.length) +
                            " bytes differ from what the checkpoint recorded (SHA-256 " + prefix.hex().substr(0, 16) +
                            "..., recorded " + recorded.sha256.substr(0, 16) +
                            "...: a checkpoint of another run, or the file was changed)" + kRefused);
    if (name == "agents.csv") {
      out.trajectory.position = recorded.length;
      out.trajectory.prefix = prefix;
    } else if (name == "predator.csv") {
      out.predator = prefix;
    } else {
      out.metrics = prefix;
    }
  }
  return out;
}

RunOutputs::RunOutputs(const Scene& scene, const std::filesystem::path& dir, const VerifiedResume* resume,
                       const std::string& run_id, Backend& rows_from)
    : scene_(scene), dir_(dir), rows_from_(rows_from) {
  const SceneParams& p = scene.params;
  const auto n = static_cast<std::size_t>(scene.agent_count());
  const std::filesystem::path ck = dir / kCheckpointName;
  if (p.output.agents) agents_ = make_trajectory_writer(scene, n, dir, resume ? &resume->trajectory : nullptr, run_id);
  if (p.predator.enabled) {
    if (resume)
      predator_.emplace(dir / "predator.csv", resume->checkpoint->output(ck, "predator.csv"),
                        resume->predator ? &*resume->predator : nullptr);
    else
      predator_.emplace(dir / "predator.csv", predator_csv_header());
  }
  if (resume)
    metrics_.emplace(dir / "metrics.csv", resume->checkpoint->output(ck, "metrics.csv"),
                     resume->metrics ? &*resume->metrics : nullptr);
  else
    metrics_.emplace(dir / "metrics.csv", metrics_csv_header());
  kept_ = resume != nullptr;
  at_job_[0] = lengths();
  worker_ = std::make_unique<OutputWorker>([this](std::uint64_t job) {
    const Lengths l = lengths();
    std::lock_guard<std::mutex> lock(marks_m_);
    if (job >= oldest_mark_) at_job_[job] = l;
  });
}

RunOutputs::~RunOutputs() {
  // The output thread may wait on a snapshot the backend completes on this thread.
  try {
    if (rows_taken_) rows_from_.finish_snapshots();
  } catch (...) {  // a device lost while the run fails: the snapshot's wait then ends broken
  }
  worker_.reset();
}

void RunOutputs::wait_idle() {
  if (rows_taken_) rows_from_.finish_snapshots();
  worker_->wait_idle();
}

void RunOutputs::write_rows(std::int64_t step, double t) {
  // One snapshot at a time: the backend refills it, so the last row job must be done with it.
  wait_idle();
  const RowSnapshot& snap =
      rows_from_.snapshot_rows(step, t, {.agents = agents_ != nullptr, .estimates = scene_.params.output.estimates});
  rows_taken_ = true;
  worker_->submit(snap.ready, [this, &snap] {
    if (agents_) agents_->write(snap);
    if (predator_) {
      write_predator_row(*predator_, snap.step, snap.t, snap.predator);
    }
  });
}

void RunOutputs::write_metrics(const StepMetrics& m) {
  worker_->submit({}, [this, m] { write_metrics_row(*metrics_, m); });
}

RunOutputs::Lengths RunOutputs::lengths() const {
  Lengths l;
  if (agents_) l.emplace_back(agents_->name(), agents_->position());
  if (predator_) l.emplace_back("predator.csv", predator_->size());
  l.emplace_back("metrics.csv", metrics_->size());
  return l;
}

RunOutputs::Mark RunOutputs::mark() {
  const Mark m{worker_->submitted()};
  std::lock_guard<std::mutex> lock(marks_m_);
  // Only the newest mark is ever cut back to: the lengths before it are not needed again.
  oldest_mark_ = m.jobs;
  at_job_.erase(at_job_.begin(), at_job_.lower_bound(m.jobs));
  return m;
}

void RunOutputs::cut_back(const Mark& mark) {
  wait_idle();
  Lengths to;
  {
    std::lock_guard<std::mutex> lock(marks_m_);
    to = at_job_.at(mark.jobs);
  }
  std::size_t i = 0;
  if (agents_) agents_->truncate(to[i++].second);
  if (predator_) predator_->truncate(to[i++].second);
  metrics_->truncate(to[i].second);
  std::lock_guard<std::mutex> lock(marks_m_);
  at_job_.clear();
  at_job_[worker_->submitted()] = lengths();
}

std::vector<OutputState> RunOutputs::sync_for_checkpoint() {
  wait_idle();
  if (agents_) agents_->sync();
  if (predator_) predator_->sync();
  metrics_->sync();
  if (!kept_) {
    if (agents_) agents_->keep_partial_on_discard();
    if (predator_) predator_->keep_partial_on_discard();
    metrics_->keep_partial_on_discard();
    kept_ = true;
  }
  std::vector<OutputState> out;
  if (agents_) out.push_back({agents_->name(), agents_->position(), agents_->digest()});
  if (predator_) out.push_back({"predator.csv", predator_->size(), predator_->sha256()});
  out.push_back({"metrics.csv", metrics_->size(), metrics_->sha256()});
  return out;
}

std::vector<OutputFile> RunOutputs::commit() {
  wait_idle();
  std::vector<OutputFile> files;
  if (agents_) {
    agents_->commit();
    files.push_back({dir_ / agents_->name(), "trajectory"});
    if (agents_->name() == "agents.h5") files.push_back({dir_ / "agents.xmf", "trajectory"});  // its XDMF sidecar
  }
  if (predator_) {
    predator_->commit();
    files.push_back({predator_->path(), "predator"});
  }
  metrics_->commit();
  files.push_back({metrics_->path(), "metrics"});
  return files;
}

}  // namespace shoal::sim
