#include "sim/run_outputs.hpp"

#include "sim/checkpoint.hpp"
#include "sim/simulation.hpp"

namespace shoal::sim {

RunOutputs::RunOutputs(const Scene& scene, const std::filesystem::path& dir, const Checkpoint* resume) : dir_(dir) {
  const SceneParams& p = scene.params;
  const auto n = static_cast<std::size_t>(scene.agent_count());
  const std::filesystem::path ck = dir / kCheckpointName;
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
    const PredatorState& q = sim.state().predator;
    *predator_ << sim.step_index() << sim.time() << q.x << q.y << q.theta << q.xd << q.yd;
    predator_->end_row();
  }
}

void RunOutputs::write_metrics(const StepMetrics& m) {
  CsvWriter& w = *metrics_;
  w << m.step << m.t << m.centroid_food_dist << m.reach_fraction << m.min_pair_dist << m.close_pairs
    << m.spacing_error << m.components << m.polarization << m.forage << m.evade << m.captured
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
