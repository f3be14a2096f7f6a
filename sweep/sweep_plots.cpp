#include "sweep/sweep_plots.hpp"

#include <unistd.h>

#include <cmath>
#include <fstream>
#include <map>
#include <memory>
#include <sstream>

#include "render/child_process.hpp"
#include "render/output_file.hpp"
#include "render/plots.hpp"
#include "render/render_error.hpp"
#include "scene/scene_schema.hpp"

namespace shoal::render {
namespace fs = std::filesystem;

namespace {

// A gnuplot single-quoted string ('' is a literal quote inside).
std::string q(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("''") : std::string(1, c);
  return out + "'";
}

// The axis label of a metric, with its unit.
std::string metric_label(std::string_view m) {
  static const std::map<std::string_view, const char*> labels = {
      {"steps", "navigation steps"},
      {"reach_time", "time until 90% reached the food [s]"},
      {"captures", "captures"},
      {"min_separation", "minimum separation over the run [m]"},
      {"min_predator_dist", "closest predator approach [m]"},
      {"final_reach_fraction", "final fraction at the food"},
      {"final_centroid_dist", "final centroid distance to the food [m]"},
      {"final_polarization", "final polarization"},
      {"final_spacing_error", "final spacing error [m]"},
      {"max_components", "maximum connected components"},
      {"final_rms_zx", "final RMS ζ_x [m]"},
      {"final_rms_zy", "final RMS ζ_y [m]"},
      {"final_rms_ztheta", "final RMS ζ_θ [rad]"}};
  const auto it = labels.find(m);
  return it == labels.end() ? std::string(m) : it->second;
}

struct Scratch {
  fs::path dir;
  explicit Scratch(const fs::path& parent) : dir(parent / (".sweep-plots-" + std::to_string(getpid()) + ".partial")) {
    std::error_code ec;
    fs::remove_all(dir, ec);
    if (!fs::create_directories(dir, ec) || ec)
      throw RenderError("cannot write plots in " + parent.string() + ": " +
                        (ec ? ec.message() : "cannot create scratch folder"));
  }
  ~Scratch() {
    std::error_code ec;
    fs::remove_all(dir, ec);
  }
};

}  // namespace

std::vector<fs::path> write_sweep_plots(const fs::path& dir, const sim::SweepPlan& plan,
                                        const std::vector<sim::PointSummary>& points) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw RenderError("cannot create " + dir.string() + ": " + ec.message());
  Scratch scratch(dir);
  // x: the first varied key if it is a number, else the point index.
  const sim::KeySpec* xkey = plan.varied.empty() ? nullptr : sim::find_key(plan.varied[0].key);
  const bool numeric_x = xkey && (xkey->type == sim::KeyType::kInt || xkey->type == sim::KeyType::kReal);
  // One curve per combination of the other varied keys (all of them when x is the index: one curve).
  std::vector<std::string> groups;
  std::vector<std::size_t> group_of(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) {
    std::string g;
    if (numeric_x)
      for (std::size_t k = 1; k < plan.varied.size(); ++k)
        g += (g.empty() ? "" : ", ") + plan.varied[k].key + "=" + points[i].first->labels[k];
    std::size_t at = 0;
    while (at < groups.size() && groups[at] != g) ++at;
    if (at == groups.size()) groups.push_back(g);
    group_of[i] = at;
  }
  std::string xtics;
  if (!numeric_x) {
    for (std::size_t i = 0; i < points.size(); ++i) {
      std::string label = plan.varied.empty() ? "all" : sim::point_label(plan, *points[i].first);
      xtics += (i ? ", " : "") + q(label) + " " + std::to_string(i);
    }
  }
  std::vector<std::unique_ptr<PartialFile>> files;
  std::string script;
  for (std::size_t k = 0; k < sim::kSweepMetrics.size(); ++k) {
    if (sim::kSweepMetrics[k] == "steps") continue;  // the same for every complete member
    bool any = false;
    for (const sim::PointSummary& p : points) any = any || p.metrics[k].n > 0;
    if (!any) continue;
    const std::string name(sim::kSweepMetrics[k]);
    const fs::path data = scratch.dir / (name + ".dat");
    {
      std::ofstream out(data);
      out.precision(17);
      for (std::size_t g = 0; g < groups.size(); ++g) {
        for (std::size_t i = 0; i < points.size(); ++i) {
          const sim::MetricSummary& m = points[i].metrics[k];
          if (group_of[i] != g || m.n == 0) continue;
          const double x = numeric_x ? std::stod(points[i].first->labels[0]) : static_cast<double>(i);
          // A single seed has no interval: a bar of zero width.
          out << x << ' ' << m.mean << ' ' << (std::isnan(m.lo) ? m.mean : m.lo) << ' '
              << (std::isnan(m.hi) ? m.mean : m.hi) << '\n';
        }
        out << "\n\n";
      }
      if (!out) throw RenderError("cannot write " + data.string());
    }
    files.push_back(std::make_unique<PartialFile>(dir / ("plot_" + name + ".png")));
    std::string plot;
    for (std::size_t g = 0; g < groups.size(); ++g)
      plot += (g ? ", " : "") + q(data.string()) + " index " + std::to_string(g) +
              " using 1:2:3:4 with yerrorlines lw 2 pt 7 title " +
              q(groups[g].empty() ? "mean, 95% interval" : groups[g]) + " noenhanced";
    script +=
        "reset\nset output " + q(files.back()->temp().string()) + "\n" +
        "set terminal pngcairo size 1200,800 enhanced font 'DejaVu Sans,13' linewidth 1.5\n"
        "set encoding utf8\nset grid lc rgb '#d0d0d0'\nset key box opaque\nset tics out nomirror\nset border 3\n"
        "set offsets graph 0.05, 0.05, 0.08, 0.08\n"
        "set title " +
        q(plan.name + ": " + name + ", mean and 95% interval over " + std::to_string(plan.seeds.size()) + " seeds") +
        " noenhanced\n" + "set ylabel " + q(metric_label(name)) + "\n" +
        (numeric_x ? "set xlabel " + q(plan.varied[0].key) + " noenhanced\n"
                   : "set xlabel 'parameter point'\nset xtics rotate by -30 noenhanced (" + xtics + ")\n") +
        "plot " + plot + "\nunset output\n";
  }
  if (files.empty()) return {};
  const fs::path script_path = scratch.dir / "sweep.gp";
  {
    std::ofstream out(script_path);
    out << script;
    if (!out) throw RenderError("cannot write " + script_path.string());
  }
  run_checked({tool_path(kGnuplotEnv, "gnuplot"), script_path.string()}, "gnuplot");
  std::vector<fs::path> written;
  for (auto& f : files) {
    f->commit();
    written.push_back(f->final_path());
  }
  return written;
}

}  // namespace shoal::render
