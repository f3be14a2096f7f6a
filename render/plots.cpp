#include "render/plots.hpp"

#include <unistd.h>

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <iostream>
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <sstream>
#include <string_view>

#include "io/trajectory_reader.hpp"
#include "io/trajectory_writer.hpp"
#include "render/child_process.hpp"
#include "render/output_file.hpp"
#include "render/render_error.hpp"
#include "sim/output_schema.hpp"

namespace shoal::render {

namespace fs = std::filesystem;

namespace {

constexpr std::size_t kMaxTrackedAgents = 8;  // curves per single-agent figure before it is unreadable
constexpr int kSnapshots = 6;                 // panels of the snapshot figure (2 x 3)
constexpr std::size_t kArrowAgents = 2000;    // above this, snapshot agents are dots, not arrows

// Colours match the video's palette in spirit, darkened for a white page.
constexpr const char* kModeColors[3] = {"#1f6fc4", "#f08a00", "#808080"};
constexpr const char* kModeNames[3] = {"foraging", "evading", "removed (captured)"};

// A CSV file read row by row, columns found by header name.
class CsvReader {
 public:
  explicit CsvReader(fs::path path) : path_(std::move(path)), in_(path_) {
    if (!in_) throw RenderError("cannot read " + path_.string());
    std::string header;
    if (!std::getline(in_, header)) throw RenderError(path_.string() + " is empty");
    split(header);
    for (std::size_t i = 0; i < fields_.size(); ++i) names_[std::string(fields_[i])] = i;
  }
  // 0-based index of `name`; throws naming the file when the column is missing.
  std::size_t column(const std::string& name) const {
    const auto it = names_.find(name);
    if (it == names_.end()) throw RenderError(path_.string() + " has no column '" + name + "'");
    return it->second;
  }
  bool has(const std::string& name) const { return names_.count(name) != 0; }
  bool next() {
    while (std::getline(in_, line_)) {
      if (line_.empty()) continue;
      split(line_);
      return true;
    }
    return false;
  }
  double get(std::size_t c) const {
    if (c >= fields_.size()) throw RenderError(path_.string() + ": short row '" + line_ + "'");
    std::string_view f = fields_[c];
    double v = 0;
    const auto r = std::from_chars(f.data(), f.data() + f.size(), v);
    if (r.ec != std::errc() || r.ptr != f.data() + f.size()) return std::numeric_limits<double>::quiet_NaN();
    return v;
  }
  const fs::path& path() const { return path_; }

 private:
  void split(const std::string& s) {
    fields_.clear();
    std::size_t start = 0;
    while (true) {
      std::size_t end = s.find(',', start);
      std::string_view f(s.data() + start, (end == std::string::npos ? s.size() : end) - start);
      while (!f.empty() && (f.back() == '\r' || f.back() == ' ')) f.remove_suffix(1);
      while (!f.empty() && f.front() == ' ') f.remove_prefix(1);
      fields_.push_back(f);
      if (end == std::string::npos) break;
      start = end + 1;
    }
  }
  fs::path path_;
  std::ifstream in_;
  std::string line_;
  std::vector<std::string_view> fields_;
  std::map<std::string, std::size_t> names_;
};

// A gnuplot single-quoted string ('' is a literal quote inside).
std::string q(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("''") : std::string(1, c);
  return out + "'";
}

// A file of the run folder (ARG1) or of the scratch folder (ARG2) as a gnuplot expression. Paths
// reach gnuplot as arguments (gnuplot -c script ARG1 ARG2), never as script text: a folder name
// with a newline or a quote cannot end a string and run `system "..."`. Only the file's own name,
// one of ours, is written into the script, and it is checked to be plain.
std::string gp_file(const fs::path& run_dir, const fs::path& file) {
  const std::string name = file.filename().string();
  bool plain = !name.empty();
  for (const char c : name)
    plain = plain && ((c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '.' ||
                      c == '_' || c == '-');
  auto norm = [](const fs::path& p) {  // "runs/x/" and "runs/./x" name the folder "runs/x" too
    fs::path n = p.lexically_normal();
    return n.has_filename() ? n : n.parent_path();
  };
  const fs::path dir = norm(file.parent_path()), run = norm(run_dir);
  const char* arg = dir == run ? "ARG1" : dir.parent_path() == run ? "ARG2" : nullptr;
  if (!plain || arg == nullptr)
    throw RenderError("plots: " + file.string() + " is not a file the plot script may name");
  return "(" + std::string(arg) + ".'/" + name + "')";
}

std::string num(double v) {
  std::ostringstream o;
  o.precision(10);
  o << v;
  return o.str();
}

// Scratch folder for data and script, removed however write_plots ends.
struct Scratch {
  fs::path dir;
  explicit Scratch(const fs::path& run_dir) : dir(run_dir / (".plots-" + std::to_string(getpid()) + ".partial")) {
    std::error_code ec;
    fs::remove_all(dir, ec);
    if (!fs::create_directories(dir, ec) || ec)
      throw RenderError("cannot write plots in " + run_dir.string() + ": " +
                        (ec ? ec.message() : "cannot create scratch folder"));
  }
  ~Scratch() {
    std::error_code ec;
    fs::remove_all(dir, ec);
  }
};

// One figure: its final name, its temporary name, and the gnuplot commands that draw it.
struct Figure {
  fs::path final_path;
  std::string commands;
};

std::string preamble(int width, int height) {
  return "set terminal pngcairo size " + std::to_string(width) + "," + std::to_string(height) +
         " enhanced font 'DejaVu Sans,13' linewidth 1.5\n"
         "set encoding utf8\nset grid lc rgb '#d0d0d0'\nset key box opaque\nset tics out nomirror\n"
         "set border 3\nset mxtics\nset mytics\n"
         // Pad autoscaled ranges so curves at a constant (v_d, w_d = 0) do not hide in the axes.
         "set offsets graph 0.02, 0.02, 0.06, 0.06\n";
}

std::string title_of(const sim::SceneParams& p, const std::string& what) {
  return q(p.scene.name + ": " + what) + " noenhanced";
}

// ---- single-agent tracking: figures 6.1-6.7 ---------------------------------------------------

// agents.csv of the run, or one exported into `scratch` from agents.h5 (single-agent runs are small).
fs::path trajectory_csv(const fs::path& run_dir, const fs::path& scratch) {
  if (fs::exists(run_dir / "agents.csv") || !fs::exists(run_dir / "agents.h5")) return run_dir / "agents.csv";
  const std::unique_ptr<sim::TrajectoryReader> reader = sim::open_trajectory(run_dir);
  const fs::path out_path = scratch / "agents.csv";
  std::ofstream out(out_path);
  out << sim::agents_csv_header(false) << '\n';
  out.precision(17);
  sim::TrajectoryFrame f;
  // The columns of agents.csv without the estimates (sim/output_schema.hpp), whatever the file holds.
  while (reader->next(f))
    for (std::size_t i = 0; i < f.size(); ++i) {
      for (std::size_t k = 0; k < sim::agent_columns(false); ++k) {
        const sim::AgentColumn& c = sim::kAgentColumns[k];
        if (k) out << ',';
        if (c.source == sim::RowSource::kStep)
          out << f.step;
        else if (c.source == sim::RowSource::kTime)
          out << f.t;
        else if (c.source == sim::RowSource::kId)
          out << i;
        else if (c.source == sim::RowSource::kMode)
          out << int{f.mode[i]};
        else
          out << (f.*c.frame)[i];
      }
      out << '\n';
    }
  if (!out) throw RenderError("cannot write " + out_path.string());
  return out_path;
}

std::vector<Figure> single_agent_figures(const fs::path& run_dir, const sim::SceneParams& p, const fs::path& scratch) {
  CsvReader csv(trajectory_csv(run_dir, scratch));
  const char* names[] = {"t", "x", "y", "xd", "yd", "zx", "zy", "ztheta", "u1", "u2", "vd", "wd"};
  std::vector<std::size_t> cols;
  for (const char* n : names) cols.push_back(csv.column(n));
  const std::size_t id_col = csv.column("id");
  std::map<std::int64_t, std::ostringstream> blocks;
  std::size_t skipped = 0;
  while (csv.next()) {
    const auto id = static_cast<std::int64_t>(csv.get(id_col));
    if (blocks.size() >= kMaxTrackedAgents && blocks.count(id) == 0) {
      ++skipped;
      continue;
    }
    std::ostringstream& o = blocks[id];
    o.precision(10);
    for (std::size_t c : cols) o << csv.get(c) << ' ';
    o << '\n';
  }
  if (blocks.empty()) throw RenderError(csv.path().string() + " has no rows to plot");
  if (skipped > 0) std::cerr << "shoal: note: tracking plots show the first " << kMaxTrackedAgents << " agents only\n";
  const fs::path data = scratch / "single.dat";
  {
    std::ofstream out(data);
    for (auto& [id, o] : blocks) out << "# agent " << id << '\n' << o.str() << "\n\n";  // one index per agent
    if (!out) throw RenderError("cannot write " + data.string());
  }
  std::vector<std::int64_t> ids;
  for (auto& [id, o] : blocks) ids.push_back(id);
  const std::string d = gp_file(run_dir, data);
  // Agents in gnuplot's colours 1, 2, ...; a reference always in red, dashed: never the agent's colour.
  auto curves = [&](int xcol, int ycol, const std::string& label, const std::string& style, bool reference = false) {
    std::string s;
    for (std::size_t i = 0; i < ids.size(); ++i) {
      const std::string name = ids.size() == 1 ? label : label + " " + std::to_string(ids[i]);
      const std::string color = reference ? "rgb '#d62728'" : std::to_string(i + 1);
      s += (s.empty() ? "" : ", ") + d + " index " + std::to_string(i) + " using " + std::to_string(xcol) + ":" +
           std::to_string(ycol) + " with lines " + style + " lc " + color + " title " + q(name);
    }
    return s;
  };
  const std::string time_axis = "set xrange [0:" + num(p.scene.duration) + "]\n";
  std::vector<Figure> figs;
  // Figure 6.1-style: the path in the plane against its reference, start marked.
  std::string traj = "set title " + title_of(p, "trajectory and reference") +
                     "\nset xlabel 'x [m]'\nset ylabel 'y [m]'\nset size ratio -1\nset key outside right top\nplot " +
                     curves(2, 3, "agent", "lw 2") + ", " + curves(4, 5, "reference", "dt 2 lw 2", true);
  for (std::size_t i = 0; i < ids.size(); ++i)
    traj += ", " + d + " index " + std::to_string(i) + " every ::0::0 using 2:3 with points pt 7 ps 1.5 lc " +
            std::to_string(i + 1) + (i == 0 ? " title 'start'" : " notitle");
  // Figure 6.1: the approaching predator that triggers the evasion, where the scene has one.
  const fs::path pred_csv = run_dir / "predator.csv";
  if (p.predator.enabled && fs::exists(pred_csv)) {
    CsvReader pc(pred_csv);
    const std::size_t cx = pc.column("x"), cy = pc.column("y");
    const fs::path pdat = scratch / "predator.dat";
    std::ofstream out(pdat);
    out.precision(10);
    while (pc.next()) out << pc.get(cx) << ' ' << pc.get(cy) << '\n';
    if (!out) throw RenderError("cannot write " + pdat.string());
    traj += ", " + gp_file(run_dir, pdat) + " using 1:2 with lines lw 1.5 lc rgb 'black' title 'predator', " +
            gp_file(run_dir, pdat) +
            " every ::0::0 using 1:2 with points pt 5 ps 1.5 lc rgb 'black' title 'predator start'";
  }
  figs.push_back({run_dir / "plot_trajectory.png", preamble(1200, 1000) + traj + "\n"});
  // Figures 6.2-6.4: the chained-form tracking errors.
  figs.push_back({run_dir / "plot_errors.png",
                  preamble(1200, 1200) + "set multiplot layout 3,1 title " + title_of(p, "tracking errors") +
                      "\nset xlabel 't [s]'\n" + time_axis + "set key right top\nset ylabel 'ζ_x [m]'\nplot " +
                      curves(1, 6, "ζ_x", "lw 2") + "\nset ylabel 'ζ_y [m]'\nplot " + curves(1, 7, "ζ_y", "lw 2") +
                      "\nset ylabel 'ζ_θ [rad]'\nplot " + curves(1, 8, "ζ_θ", "lw 2") + "\nunset multiplot\n"});
  // Figures 6.5-6.7: inputs against the reference velocities.
  figs.push_back({run_dir / "plot_inputs.png",
                  preamble(1200, 1000) + "set multiplot layout 2,1 title " + title_of(p, "control inputs") +
                      "\nset xlabel 't [s]'\n" + time_axis + "set key right top\nset ylabel 'speed [m/s]'\nplot " +
                      curves(1, 9, "u_1", "lw 2") + ", " + curves(1, 11, "v_d", "dt 2 lw 2", true) +
                      "\nset ylabel 'turn rate [rad/s]'\nplot " + curves(1, 10, "u_2", "lw 2") + ", " +
                      curves(1, 12, "w_d", "dt 2 lw 2", true) + "\nunset multiplot\n"});
  return figs;
}

// ---- fleet: snapshots (figures 6.30-6.51) and metrics over time -----------------------------

struct PredatorTrack {
  std::vector<std::int64_t> step;
  std::vector<double> x, y;
};

PredatorTrack read_predator(const fs::path& path) {
  PredatorTrack tr;
  if (!fs::exists(path)) return tr;
  CsvReader csv(path);
  const std::size_t cs = csv.column("step"), cx = csv.column("x"), cy = csv.column("y");
  while (csv.next()) {
    tr.step.push_back(static_cast<std::int64_t>(csv.get(cs)));
    tr.x.push_back(csv.get(cx));
    tr.y.push_back(csv.get(cy));
  }
  return tr;
}

std::vector<Figure> snapshot_figure(const fs::path& run_dir, const sim::SceneParams& p, const fs::path& scratch) {
  if (!sim::has_trajectory(run_dir)) {
    std::cerr << "shoal: note: no agents.csv or agents.h5 in " << run_dir.string() << " (not written for this run); "
              << "fleet snapshot plot skipped\n";
    return {};
  }
  const std::unique_ptr<sim::TrajectoryReader> reader = sim::open_trajectory(run_dir);
  // Six instants spread over the frames written, first and last included.
  const std::uint64_t frames = reader->frames();
  if (frames == 0) throw RenderError(reader->path().string() + " has no rows to plot");
  const int k = static_cast<int>(std::min<std::uint64_t>(kSnapshots, frames));
  std::vector<std::uint64_t> chosen;
  for (int i = 0; i < k; ++i) {
    const auto idx = k == 1 ? 0
                            : static_cast<std::uint64_t>(
                                  std::llround(static_cast<double>(i) * static_cast<double>(frames - 1) / (k - 1)));
    if (chosen.empty() || chosen.back() != idx) chosen.push_back(idx);
  }
  std::vector<double> times;
  std::vector<std::int64_t> steps;
  std::vector<std::array<std::ostringstream, 3>> rows(chosen.size());
  std::vector<std::array<std::size_t, 3>> counts(chosen.size(), std::array<std::size_t, 3>{0, 0, 0});
  // One range for every panel: shared, equal-aspect axes.
  double xmin = std::numeric_limits<double>::infinity(), xmax = -xmin, ymin = xmin, ymax = -xmin;
  {
    const double arrow = 0.6 * p.navigation.spacing;  // heading arrows of 0.6 r, m
    sim::TrajectoryFrame f;
    std::size_t next = 0;
    for (std::uint64_t frame = 0; next < chosen.size() && reader->next(f); ++frame) {
      if (frame != chosen[next]) continue;
      times.push_back(f.t);
      steps.push_back(f.step);
      for (std::size_t i = 0; i < f.size(); ++i) {
        const std::size_t mode = f.mode[i] <= 2 ? f.mode[i] : 0;
        std::ostringstream& o = rows[next][mode];
        o.precision(9);
        o << f.x[i] << ' ' << f.y[i] << ' ' << arrow * std::cos(f.theta[i]) << ' ' << arrow * std::sin(f.theta[i])
          << '\n';
        ++counts[next][mode];
        xmin = std::min(xmin, f.x[i]);
        xmax = std::max(xmax, f.x[i]);
        ymin = std::min(ymin, f.y[i]);
        ymax = std::max(ymax, f.y[i]);
      }
      ++next;
    }
  }
  const PredatorTrack pred = read_predator(run_dir / "predator.csv");
  if (p.navigation.enabled) {
    xmin = std::min(xmin, p.food.x);
    xmax = std::max(xmax, p.food.x);
    ymin = std::min(ymin, p.food.y);
    ymax = std::max(ymax, p.food.y);
  }
  auto predator_at = [&](std::int64_t step) -> std::optional<std::size_t> {
    const auto it = std::upper_bound(pred.step.begin(), pred.step.end(), step);
    if (!p.predator.enabled || it == pred.step.begin()) return std::nullopt;
    return static_cast<std::size_t>(it - pred.step.begin()) - 1;
  };
  for (std::int64_t s : steps) {
    if (auto j = predator_at(s)) {
      xmin = std::min(xmin, pred.x[*j] - p.navigation.r_p);
      xmax = std::max(xmax, pred.x[*j] + p.navigation.r_p);
      ymin = std::min(ymin, pred.y[*j] - p.navigation.r_p);
      ymax = std::max(ymax, pred.y[*j] + p.navigation.r_p);
    }
  }
  const double pad = 0.05 * std::max({xmax - xmin, ymax - ymin, 10.0});
  const fs::path data = scratch / "snapshots.dat";
  std::ofstream out(data);
  int index = 0;
  std::string script = preamble(1800, 1250) + "set multiplot layout 2,3 title " + title_of(p, "fleet snapshots") +
                       "\nset size ratio -1\nset xlabel 'x [m]'\nset ylabel 'y [m]'\nset offsets 0, 0, 0, 0\n" +
                       "set xrange [" + num(xmin - pad) + ":" + num(xmax + pad) + "]\nset yrange [" + num(ymin - pad) +
                       ":" + num(ymax + pad) + "]\n";
  // The legend (first panel) lists every mode present in any panel.
  std::array<bool, 3> present{false, false, false};
  for (const auto& c : counts)
    for (std::size_t m = 0; m < 3; ++m) present[m] = present[m] || c[m] > 0;
  std::size_t n_max = 0;
  for (const auto& c : counts) n_max = std::max(n_max, c[0] + c[1] + c[2]);
  const std::string style = n_max <= kArrowAgents ? "using 1:2:3:4 with vectors head filled size screen 0.006,20 lw 1.2"
                                                  : "using 1:2 with points pt 7 ps 0.3";
  for (std::size_t i = 0; i < chosen.size(); ++i) {
    std::string plot;
    for (std::size_t m = 0; m < 3; ++m) {
      if (counts[i][m] == 0) {
        // A mode absent here but present elsewhere still gets its legend entry in the first panel.
        if (i == 0 && present[m])
          plot += std::string(plot.empty() ? "" : ", ") + "NaN with points pt 7 lc rgb '" + kModeColors[m] +
                  "' title '" + kModeNames[m] + "'";
        continue;
      }
      out << rows[i][m].str() << "\n\n";
      plot += std::string(plot.empty() ? "" : ", ") + gp_file(run_dir, data) + " index " + std::to_string(index++) +
              " " + style + " lc rgb '" + kModeColors[m] + "' title '" + kModeNames[m] + "'";
    }
    std::string objects;
    // The predator at this step (the last row at or before it), with its r_p and 2 r_p circles.
    if (auto j = predator_at(steps[i])) {
      out << pred.x[*j] << ' ' << pred.y[*j] << "\n\n\n";
      plot += ", " + gp_file(run_dir, data) + " index " + std::to_string(index++) +
              " using 1:2 with points pt 9 ps 2.5 lc rgb '#d62728' title 'predator'";
      for (int ring = 1; ring <= 2; ++ring)
        objects += "set object " + std::to_string(ring) + " circle at " + num(pred.x[*j]) + "," + num(pred.y[*j]) +
                   " size " + num(ring * p.navigation.r_p) + " fs empty border lc rgb '#d62728' dt " +
                   std::to_string(ring) + " front\n";
    }
    if (p.navigation.enabled) {
      out << p.food.x << ' ' << p.food.y << "\n\n\n";
      plot += ", " + gp_file(run_dir, data) + " index " + std::to_string(index++) +
              " using 1:2 with points pt 5 ps 2 lc rgb '#2ca02c' title 'food'";
    }
    script += objects + "set title " + q("t = " + num(std::round(times[i] * 100) / 100) + " s") + "\n" +
              (i == 0 ? "set key top left\n" : "unset key\n") + "plot " + plot + "\nunset object 1\nunset object 2\n";
  }
  script += "unset multiplot\n";
  if (!out) throw RenderError("cannot write " + data.string());
  return {{run_dir / "plot_snapshots.png", script}};
}

std::vector<Figure> metrics_figure(const fs::path& run_dir, const sim::SceneParams& p) {
  const fs::path path = run_dir / "metrics.csv";
  CsvReader csv(path);
  auto col = [&](const std::string& name) { return std::to_string(csv.column(name) + 1); };
  const std::string d = gp_file(run_dir, path) + " skip 1";
  const std::string t = col("t");
  auto line = [&](const std::string& name, const std::string& label, const std::string& style = "lw 2") {
    return d + " using " + t + ":" + col(name) + " with lines " + style + " title " + q(label);
  };
  std::string s = preamble(1600, p.predator.enabled ? 1700 : 1300) + "set datafile separator ','\n" +
                  "set multiplot layout " + (p.predator.enabled ? "4" : "3") + ",2 title " +
                  title_of(p, "fleet metrics") + "\nset xlabel 't [s]'\nset xrange [0:" + num(p.scene.duration) +
                  "]\nset key right top\n";
  s += "set ylabel 'distance [m]'\nplot " + line("centroid_food_dist", "centroid to food") + "\n";
  s += "set ylabel 'fraction'\nset yrange [0:1.05]\nplot " + line("reach_fraction", "reached food") + ", " +
       line("polarization", "polarization") + "\nset autoscale y\n";
  s += "set ylabel 'distance [m]'\nplot " + line("min_pair_dist", "min pair distance") + ", " +
       line("spacing_error", "spacing error") + ", " + num(p.metrics.safety_distance) +
       " with lines dt 2 lc rgb 'black' title 'safety distance'\n";
  s += "set ylabel 'count'\nplot " + line("close_pairs", "pairs closer than safety") + ", " +
       line("components", "connected components") + "\n";
  s += "set ylabel 'agents'\nplot " + line("forage", "foraging", std::string("lw 2 lc rgb '") + kModeColors[0] + "'") +
       ", " + line("evade", "evading", std::string("lw 2 lc rgb '") + kModeColors[1] + "'") + ", " +
       line("captured", "removed (captured)", std::string("lw 2 lc rgb '") + kModeColors[2] + "'") + "\n";
  s += "set ylabel 'RMS error'\nplot " + line("rms_zx", "ζ_x [m]") + ", " + line("rms_zy", "ζ_y [m]") + ", " +
       line("rms_ztheta", "ζ_θ [rad]") + "\n";
  if (p.predator.enabled) {
    s += "set ylabel 'distance [m]'\nplot " + line("min_predator_dist", "nearest agent to predator") + ", " +
         num(p.navigation.r_p) + " with lines dt 2 lc rgb '#d62728' title 'r_p', " + num(2 * p.navigation.r_p) +
         " with lines dt 3 lc rgb '#d62728' title '2 r_p'\n";
    s += "set ylabel 'captures'\nplot " + line("captures", "captures so far", "lw 2 lc rgb '#d62728'") + "\n";
  }
  s += "unset multiplot\n";
  return {{run_dir / "plot_metrics.png", s}};
}

}  // namespace

std::vector<fs::path> write_plots(const fs::path& run_dir, const sim::SceneParams& p) {
  if (!fs::is_directory(run_dir)) throw RenderError("run folder " + run_dir.string() + " does not exist");
  Scratch scratch(run_dir);
  std::vector<Figure> figs;
  if (!p.navigation.enabled) {
    figs = single_agent_figures(run_dir, p, scratch.dir);
  } else {
    figs = snapshot_figure(run_dir, p, scratch.dir);
    for (Figure& f : metrics_figure(run_dir, p)) figs.push_back(std::move(f));
  }
  if (figs.empty()) return {};
  // One gnuplot run draws every figure, each into its `.partial` name.
  std::vector<std::unique_ptr<PartialFile>> files;
  std::string script;
  for (const Figure& f : figs) {
    files.push_back(std::make_unique<PartialFile>(f.final_path));
    script += "reset\nset output " + gp_file(run_dir, files.back()->temp()) + "\n" + f.commands + "unset output\n";
  }
  const fs::path script_path = scratch.dir / "plots.gp";
  {
    std::ofstream out(script_path);
    out << script;
    if (!out) throw RenderError("cannot write " + script_path.string());
  }
  // The folders as absolute paths: a name starting with '<' or '|' would be a pipe to gnuplot.
  std::error_code ec;
  const fs::path abs_run = fs::absolute(run_dir, ec);
  if (ec) throw RenderError("plots: cannot resolve " + run_dir.string() + ": " + ec.message());
  // The script too: gnuplot loads a name starting with '<' from a command.
  const fs::path abs_scratch = abs_run / scratch.dir.filename();
  run_checked({tool_path(kGnuplotEnv, "gnuplot"), "-c", (abs_scratch / script_path.filename()).string(),
               abs_run.string(), abs_scratch.string()},
              "gnuplot");
  std::vector<fs::path> written;
  for (auto& f : files) {
    f->commit();
    written.push_back(f->final_path());
  }
  return written;
}

}  // namespace shoal::render
