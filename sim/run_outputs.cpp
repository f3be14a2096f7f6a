#include "sim/run_outputs.hpp"

#include "sim/checkpoint.hpp"
#include "sim/partial_path.hpp"
#include "sim/simulation.hpp"

namespace shoal::sim {

namespace {

// Before a resume touches anything (issue 15, class 7): every output the checkpoint records is
// there once (X or X.partial, not both), a regular file and not a link, and, for the CSVs, at
// least as long as recorded. A refusal is a CheckpointError (exit 2) and leaves the folder exactly
// as it was: nothing has been renamed or cut yet.
void check_resume_outputs(const Scene& scene, const std::filesystem::path& dir, const Checkpoint& c) {
  namespace fs = std::filesystem;
  const SceneParams& p = scene.params;
  const fs::path ck = dir / kCheckpointName;
  std::vector<std::string> names;
  if (p.output.agents) names.push_back(trajectory_file_name(p));
  if (p.predator.enabled) names.emplace_back("predator.csv");
  names.emplace_back("metrics.csv");
  for (const std::string& name : names) {
    const std::uint64_t recorded = c.output(ck, name);
    const fs::path final_path = dir / name, temp = partial_name(final_path);
    std::error_code ec;
    const fs::file_status fs_final = fs::symlink_status(final_path, ec), fs_temp = fs::symlink_status(temp, ec);
    const bool have_final = fs::exists(fs_final), have_temp = fs::exists(fs_temp);
    const std::string refused = "; not resumed, the folder is left as it was";
    if (have_final && have_temp)
      throw CheckpointError(final_path.string() + ": both it and its .partial exist; remove the stale one" + refused);
    if (!have_final && !have_temp) throw CheckpointError(final_path.string() + ": missing" + refused);
    const fs::path& f = have_temp ? temp : final_path;
    if (!fs::is_regular_file(have_temp ? fs_temp : fs_final))
      throw CheckpointError(f.string() + ": not a regular file (a link, folder or device)" + refused);
    if (name.size() > 4 && name.compare(name.size() - 4, 4, ".csv") == 0) {
      const std::uint64_t have = fs::file_size(f, ec);
      if (ec || have < recorded)
        throw CheckpointError(f.string() + ": has " + std::to_string(ec ? 0 : have) + " bytes, the checkpoint " +
                              "recorded " + std::to_string(recorded) + refused);
    }
  }
}

}  // namespace

RunOutputs::RunOutputs(const Scene& scene, const std::filesystem::path& dir, const Checkpoint* resume) : dir_(dir) {
  const SceneParams& p = scene.params;
  const auto n = static_cast<std::size_t>(scene.agent_count());
  const std::filesystem::path ck = dir / kCheckpointName;
  if (resume) check_resume_outputs(scene, dir, *resume);
  auto resume_at = [&](const std::string& name) -> std::optional<std::uint64_t> {
    if (!resume) return std::nullopt;
    return resume->output(ck, name);
  };
  if (p.output.agents) agents_ = make_trajectory_writer(p, n, dir, resume_at(trajectory_file_name(p)));
  if (p.predator.enabled) {
    if (resume) predator_.emplace(dir / "predator.csv", *resume_at("predator.csv"));
    else predator_.emplace(dir / "predator.csv", kPredatorHeader);
  }
  if (resume) metrics_.emplace(dir / "metrics.csv", *resume_at("metrics.csv"));
  else metrics_.emplace(dir / "metrics.csv", kMetricsHeader);
  kept_ = resume != nullptr;
}

void RunOutputs::write_rows(const Simulation& sim) {
  if (agents_) agents_->write(sim);
  if (predator_) {
    const PredatorState& q = sim.backend().predator();
    *predator_ << sim.step_index() << sim.time() << q.x << q.y << q.theta << q.xd << q.yd;
    predator_->end_row();
  }
}

void RunOutputs::write_metrics(const StepMetrics& m) {
  CsvWriter& w = *metrics_;
  w << m.step << m.t << m.centroid_food_dist << m.reach_fraction << m.min_pair_dist << m.close_pairs
    << m.spacing_error << m.spacing_in_band << m.components << m.polarization << m.forage << m.evade << m.captured
    << m.min_predator_dist << m.captures << m.rms_zx << m.rms_zy << m.rms_ztheta;
  w.end_row();
}

RunOutputs::Lengths RunOutputs::mark() const {
  Lengths l;
  if (agents_) l.emplace_back(agents_->name(), agents_->position());
  if (predator_) l.emplace_back("predator.csv", predator_->size());
  l.emplace_back("metrics.csv", metrics_->size());
  return l;
}

void RunOutputs::cut_back(const Lengths& mark) {
  std::size_t i = 0;
  if (agents_) agents_->truncate(mark[i++].second);
  if (predator_) predator_->truncate(mark[i++].second);
  metrics_->truncate(mark[i].second);
}

RunOutputs::Lengths RunOutputs::sync_for_checkpoint() {
  if (agents_) agents_->sync();
  if (predator_) predator_->sync();
  metrics_->sync();
  if (!kept_) {
    if (agents_) agents_->keep_partial_on_discard();
    if (predator_) predator_->keep_partial_on_discard();
    metrics_->keep_partial_on_discard();
    kept_ = true;
  }
  return mark();
}

std::vector<OutputFile> RunOutputs::commit() {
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
