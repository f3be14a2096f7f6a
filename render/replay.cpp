#include "render/replay.hpp"

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>

#include "io/trajectory_reader.hpp"
#include "kernels/types.hpp"
#include "render/plots.hpp"
#include "render/render_error.hpp"
#include "render/video_recorder.hpp"
#include "scene/scene_schema.hpp"

namespace shoal::render {

namespace fs = std::filesystem;

namespace {

// A numeric column of a CSV written by shoal (metrics.csv, predator.csv), by header name.
struct Table {
  std::vector<std::string> names;
  std::vector<std::vector<double>> rows;
  std::size_t column(const std::string& name, const fs::path& path) const {
    for (std::size_t i = 0; i < names.size(); ++i)
      if (names[i] == name) return i;
    throw RenderError(path.string() + " has no column '" + name + "'");
  }
};

Table read_table(const fs::path& path) {
  Table t;
  std::ifstream in(path);
  if (!in) return t;
  std::string line;
  auto split = [](const std::string& s) {
    std::vector<std::string> out;
    std::size_t start = 0;
    while (true) {
      const std::size_t end = s.find(',', start);
      out.push_back(s.substr(start, end == std::string::npos ? std::string::npos : end - start));
      if (end == std::string::npos) break;
      start = end + 1;
    }
    return out;
  };
  if (!std::getline(in, line)) return t;
  t.names = split(line);
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    std::vector<double> r;
    for (const std::string& f : split(line)) r.push_back(f.empty() ? std::nan("") : std::strtod(f.c_str(), nullptr));
    t.rows.push_back(std::move(r));
  }
  return t;
}

}  // namespace

sim::SceneParams run_parameters(const fs::path& run_dir) {
  const fs::path path = run_dir / "run.json";
  std::ifstream in(path);
  if (!in) throw sim::SceneError(path.string() + ": cannot open (not a shoal run folder?)");
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& e) {
    throw sim::SceneError(path.string() + ": not valid JSON");
  }
  if (!j.contains("parameters") || !j["parameters"].is_object())
    throw sim::SceneError(path.string() + ": no \"parameters\" object");
  sim::SceneParams p;
  for (const auto& [key, value] : j["parameters"].items()) {
    if (key == "agents") continue;  // [[agents]]: the trajectory holds the fleet
    const sim::KeySpec* k = sim::find_key(key);
    if (!k) continue;  // a key of another version: not needed to draw
    const std::string text = value.is_string() ? value.get<std::string>() : value.dump();
    try {
      sim::set_from_string(*k, p, text);
    } catch (const sim::SceneError& e) {
      throw sim::SceneError(path.string() + ": parameters: " + e.what());
    }
  }
  return p;
}

std::vector<fs::path> replot_run(const fs::path& run_dir) {
  const sim::SceneParams p = run_parameters(run_dir);
  return write_plots(run_dir, p);
}

std::int64_t render_run(const fs::path& run_dir, const ReplayOptions& options) {
  sim::SceneParams p = run_parameters(run_dir);
  auto set = [&p](const char* key, const char* flag, const std::string& value) {
    if (value.empty()) return;
    try {
      sim::set_from_string(*sim::find_key(key), p, value);
    } catch (const sim::SceneError&) {
      throw sim::SceneError(std::string(flag) + " " + value + ": must be one of " +
                            std::string(sim::find_key(key)->choices));
    }
  };
  set("video.camera", "--camera", options.camera);
  set("video.color_by", "--color-by", options.color_by);
  set("video.draw", "--draw", options.draw);
  if (options.mp4.empty() && options.frames_dir.empty())
    throw sim::SceneError("shoal render: nothing to write (give --video FILE or --frames DIR)");
  if (!sim::has_trajectory(run_dir))
    throw sim::SceneError(run_dir.string() +
                          ": no agents.csv or agents.h5 to render (the run had output.agents = false)");
  if (!options.mp4.empty() && fs::exists(options.mp4) && !options.force)
    throw sim::SceneError(options.mp4.string() + ": file exists (use --force to replace it)");
  std::unique_ptr<sim::TrajectoryReader> reader = sim::open_trajectory(run_dir);

  const fs::path predator_path = run_dir / "predator.csv", metrics_path = run_dir / "metrics.csv";
  const Table predator = read_table(predator_path), metrics = read_table(metrics_path);
  std::size_t pt = 0, px = 0, py = 0, pth = 0, ms = 0, mc = 0;
  if (!predator.rows.empty()) {
    pt = predator.column("t", predator_path);
    px = predator.column("x", predator_path);
    py = predator.column("y", predator_path);
    pth = predator.column("theta", predator_path);
  }
  if (!metrics.rows.empty()) {
    ms = metrics.column("step", metrics_path);
    mc = metrics.column("captures", metrics_path);
  }

  sim::TrajectoryFrame f;
  bool more = reader->next(f);
  // Estimate errors need the estimates: stored only by a run with output.estimates = true.
  const bool by_estimate =
      p.video.color_by == sim::ColorBy::kFoodEstimateError || p.video.color_by == sim::ColorBy::kPredatorEstimateError;
  if (by_estimate && more && f.wf_x.size() != f.size())
    throw sim::SceneError(reader->path().string() + ": no estimate columns to colour by " +
                          std::string(sim::choice_name("video.color_by", static_cast<std::uint8_t>(p.video.color_by))) +
                          " (run the scene with --set output.estimates=true)");
  VideoRecorder recorder(p, options.mp4, options.frames_dir);
  std::size_t prow = 0, mrow = 0;
  for (; more; more = reader->next(f)) {
    sim::FrameView v;
    v.t = f.t;
    v.step = f.step;
    v.x = f.x;
    v.y = f.y;
    v.theta = f.theta;
    v.mode = f.mode;
    for (std::uint8_t m : f.mode) {
      if (m == static_cast<std::uint8_t>(kernels::Mode::kForage))
        ++v.counts.forage;
      else if (m == static_cast<std::uint8_t>(kernels::Mode::kEvade))
        ++v.counts.evade;
      else if (m == static_cast<std::uint8_t>(kernels::Mode::kCaptured))
        ++v.counts.captured;
    }
    // The predator row of this instant (predator.csv is written with agents.csv, row for row).
    while (prow + 1 < predator.rows.size() && predator.rows[prow + 1][pt] <= f.t) ++prow;
    if (!predator.rows.empty() && p.predator.enabled) {
      v.has_predator = true;
      v.predator_x = predator.rows[prow][px];
      v.predator_y = predator.rows[prow][py];
      v.predator_theta = predator.rows[prow][pth];
      v.r_p = p.navigation.r_p;
    }
    // Captures so far: metrics.csv's row of the last completed step.
    while (mrow < metrics.rows.size() && metrics.rows[mrow][ms] <= static_cast<double>(f.step)) ++mrow;
    v.captures = mrow > 0 ? static_cast<std::int64_t>(metrics.rows[mrow - 1][mc]) : 0;
    v.has_food = p.navigation.enabled;
    v.food_x = p.food.x;
    v.food_y = p.food.y;
    v.u1 = f.u1;
    v.xd = f.xd;
    v.yd = f.yd;
    v.wf_x = f.wf_x;
    v.wf_y = f.wf_y;
    v.wp_x = f.wp_x;
    v.wp_y = f.wp_y;
    recorder.add_frame(v);
  }
  recorder.finish();
  return recorder.frames();
}

}  // namespace shoal::render
