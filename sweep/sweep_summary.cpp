#include "sweep/sweep_summary.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <limits>
#include <map>

#include "core/output.hpp"

namespace shoal::sim {
namespace {

namespace fs = std::filesystem;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::vector<std::string_view> split(std::string_view s) {
  std::vector<std::string_view> out;
  std::size_t start = 0;
  while (true) {
    const std::size_t end = s.find(',', start);
    out.push_back(s.substr(start, (end == std::string_view::npos ? s.size() : end) - start));
    if (end == std::string_view::npos) return out;
    start = end + 1;
  }
}

double parse(std::string_view f) {
  double v = 0;
  const auto r = std::from_chars(f.data(), f.data() + f.size(), v);
  return r.ec == std::errc() && r.ptr == f.data() + f.size() ? v : kNaN;
}

// Shortest round-trip text; NaN is an empty field.
std::string num(double v) {
  if (std::isnan(v)) return "";
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

std::string quoted(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string out = "\"";
  for (char c : s) {
    if (c == '"')
      out += "\"\"";
    else if (c == '\n')
      out += ' ';
    else
      out += c;
  }
  return out + "\"";
}

// Appends ",field" (GCC 12 warns falsely about `"," + s`: its bug 105329).
void field(std::string& out, std::string_view f) {
  out += ',';
  out += f;
}

std::string varied_header(const SweepPlan& plan) {
  std::string h;
  for (const VariedKey& v : plan.varied) field(h, v.key);
  return h;
}

std::string varied_values(const SweepMember& m) {
  std::string s;
  for (const std::string& l : m.labels) field(s, quoted(l));
  return s;
}

}  // namespace

std::vector<double> member_metrics(const fs::path& metrics_csv) {
  std::ifstream in(metrics_csv, std::ios::binary);
  if (!in) throw OutputError(metrics_csv.string() + ": cannot read");
  std::string line;
  if (!std::getline(in, line)) throw OutputError(metrics_csv.string() + ": empty");
  const std::vector<std::string_view> header = split(line);
  auto col = [&](std::string_view name) {
    const auto it = std::find(header.begin(), header.end(), name);
    if (it == header.end()) throw OutputError(metrics_csv.string() + ": no column " + std::string(name));
    return static_cast<std::size_t>(it - header.begin());
  };
  const std::size_t c_step = col("step"), c_t = col("t"), c_reach = col("reach_fraction"),
                    c_pair = col("min_pair_dist"), c_cap = col("captures"), c_pred = col("min_predator_dist"),
                    c_food = col("centroid_food_dist"), c_pol = col("polarization"), c_spacing = col("spacing_error"),
                    c_comp = col("components"), c_zx = col("rms_zx"), c_zy = col("rms_zy"), c_zt = col("rms_ztheta");
  double rows = 0, reach_time = kNaN, min_sep = kNaN, min_pred = kNaN, max_comp = kNaN;
  std::string last_line;
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    const std::vector<std::string_view> f = split(line);
    if (f.size() != header.size())
      throw OutputError(metrics_csv.string() + ": row " + num(rows + 1) + " has " + std::to_string(f.size()) +
                        " fields, the header " + std::to_string(header.size()));
    ++rows;
    // The run loop's reach time: the first step with at least 90% of the agents at the food.
    if (std::isnan(reach_time) && parse(f[c_reach]) >= 0.9) reach_time = parse(f[c_t]);
    // fmin skips NaN (empty fields: no pair within range, no predator).
    min_sep = std::fmin(min_sep, parse(f[c_pair]));
    min_pred = std::fmin(min_pred, parse(f[c_pred]));
    max_comp = std::fmax(max_comp, parse(f[c_comp]));
    last_line = line;
  }
  if (rows == 0) throw OutputError(metrics_csv.string() + ": no rows");
  const std::vector<std::string_view> last = split(last_line);
  // Navigation steps completed: the last row's step (rows may be every metrics.every steps).
  return {parse(last[c_step]),
          reach_time,
          parse(last[c_cap]),
          min_sep,
          min_pred,
          parse(last[c_reach]),
          parse(last[c_food]),
          parse(last[c_pol]),
          parse(last[c_spacing]),
          max_comp,
          parse(last[c_zx]),
          parse(last[c_zy]),
          parse(last[c_zt])};
}

double student_t975(std::int64_t df) {
  // Exact to 3 decimals for df <= 30 (standard tables); above, the Cornish-Fisher expansion about
  // z = 1.959964, within 1e-4 of the exact quantile there.
  static constexpr double kTable[31] = {0,     12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228,
                                        2.201, 2.179,  2.160, 2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080,
                                        2.074, 2.069,  2.064, 2.060, 2.056, 2.052, 2.048, 2.045, 2.042};
  if (df < 1) return kNaN;
  if (df <= 30) return kTable[df];
  const double z = 1.959963984540054, n = static_cast<double>(df);
  const double z3 = z * z * z, z5 = z3 * z * z, z7 = z5 * z * z;
  return z + (z3 + z) / (4 * n) + (5 * z5 + 16 * z3 + 3 * z) / (96 * n * n) +
         (3 * z7 + 19 * z5 + 17 * z3 - 15 * z) / (384 * n * n * n);
}

std::string runs_csv(const SweepPlan& plan, const std::vector<MemberRecord>& records) {
  std::string out = "member,folder";
  out += varied_header(plan);
  out += ",seed,status,exit_code,wall_s";
  for (std::string_view m : kSweepMetrics) field(out, m);
  out += ",error\n";
  const auto total = static_cast<std::int64_t>(plan.members.size());
  for (const SweepMember& m : plan.members) {
    const MemberRecord& r = records[static_cast<std::size_t>(m.index)];
    out += std::to_string(m.index);
    field(out, member_name(m.index, total));
    out += varied_values(m);
    field(out, std::to_string(m.seed));
    field(out, r.status);
    field(out, r.exit_code >= 0 ? std::to_string(r.exit_code) : std::string());
    field(out, r.status == "not_started" ? std::string() : num(r.wall_seconds));
    for (std::size_t i = 0; i < kSweepMetrics.size(); ++i)
      field(out, i < r.metrics.size() ? num(r.metrics[i]) : std::string());
    field(out, quoted(r.error));
    out += '\n';
  }
  return out;
}

std::vector<PointSummary> summarize(const SweepPlan& plan, const std::vector<MemberRecord>& records) {
  std::vector<PointSummary> out;
  // Members are stored point by point, seeds innermost: one contiguous block per point.
  const std::size_t seeds = plan.seeds.size();
  for (std::int64_t point = 0; point < plan.points; ++point) {
    const std::size_t first = static_cast<std::size_t>(point) * seeds;
    PointSummary p;
    p.point = point;
    p.first = &plan.members[first];
    p.members = static_cast<std::int64_t>(seeds);
    for (std::size_t i = first; i < first + seeds; ++i) p.complete += records[i].status == "complete" ? 1 : 0;
    for (std::size_t k = 0; k < kSweepMetrics.size(); ++k) {
      std::vector<double> v;
      for (std::size_t i = first; i < first + seeds; ++i) {
        const MemberRecord& r = records[i];
        if (r.status == "complete" && k < r.metrics.size() && !std::isnan(r.metrics[k])) v.push_back(r.metrics[k]);
      }
      MetricSummary m;
      m.n = static_cast<std::int64_t>(v.size());
      double sum = 0;
      for (double x : v) sum += x;
      m.mean = v.empty() ? kNaN : sum / static_cast<double>(v.size());
      m.lo = m.hi = kNaN;
      if (v.size() > 1) {
        double ss = 0;
        for (double x : v) ss += (x - m.mean) * (x - m.mean);
        const double n = static_cast<double>(v.size());
        const double half = student_t975(m.n - 1) * std::sqrt(ss / (n - 1)) / std::sqrt(n);
        m.lo = m.mean - half;
        m.hi = m.mean + half;
      }
      p.metrics.push_back(m);
    }
    out.push_back(std::move(p));
  }
  return out;
}

std::string summary_csv(const SweepPlan& plan, const std::vector<MemberRecord>& records) {
  std::string out = "point";
  out += varied_header(plan);
  out += ",members,complete";
  for (std::string_view m : kSweepMetrics)
    for (const char* suffix : {"_n", "_mean", "_lo", "_hi"}) {
      field(out, m);
      out += suffix;
    }
  out += '\n';
  for (const PointSummary& p : summarize(plan, records)) {
    out += std::to_string(p.point);
    out += varied_values(*p.first);
    field(out, std::to_string(p.members));
    field(out, std::to_string(p.complete));
    for (const MetricSummary& m : p.metrics) {
      field(out, std::to_string(m.n));
      field(out, num(m.mean));
      field(out, num(m.lo));
      field(out, num(m.hi));
    }
    out += '\n';
  }
  return out;
}

}  // namespace shoal::sim
