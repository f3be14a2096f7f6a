#include "scene/scene_schema.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <limits>
#include <sstream>
#include <type_traits>
#include <vector>

namespace shoal::sim {
namespace {

// K(key, member, type, lo, hi, lo_open, choices, unit, doc)
#define SHOAL_KEY(key, member, type, lo, hi, open, choices, unit, doc)                                \
  KeySpec {                                                                                           \
    key, type, lo, hi, open, choices, unit, doc, [](SceneParams& s) -> FieldRef { return &s.member; } \
  }
#define REAL(key, member, lo, hi, open, unit, doc) SHOAL_KEY(key, member, KeyType::kReal, lo, hi, open, "", unit, doc)
#define INT(key, member, lo, hi, unit, doc) SHOAL_KEY(key, member, KeyType::kInt, lo, hi, false, "", unit, doc)
#define BOOL(key, member, doc) SHOAL_KEY(key, member, KeyType::kBool, 0, 0, false, "", "", doc)
#define TEXT(key, member, doc) SHOAL_KEY(key, member, KeyType::kString, 0, 0, false, "", "", doc)
// A choice is an enum with std::uint8_t underneath, stored through its bytes (std::uint8_t may alias).
#define CHOICE(key, member, choices, doc)                                                               \
  KeySpec {                                                                                             \
    key, KeyType::kChoice, 0, 0, false, choices, "", doc, [](SceneParams& s) -> FieldRef {              \
      static_assert(sizeof(s.member) == 1 && std::is_enum_v<decltype(s.member)>, "choice: uint8 enum"); \
      return ChoiceRef{reinterpret_cast<std::uint8_t*>(&s.member)};                                     \
    }                                                                                                   \
  }

const std::vector<KeySpec>& table() {
  static const std::vector<KeySpec> keys = {
      TEXT("scene.name", scene.name,
           "name of the scene (letters, digits, . _ -; at most 100): summaries, plot titles, runs/<name>"),
      TEXT("scene.description", scene.description, "free text"),
      INT("scene.seed", scene.seed, 0, 9.007199254740992e15, "1", "seed of the counter-based random streams"),
      REAL("scene.duration", scene.duration, 0, 1e7, true, "s", "simulated time; steps = duration / dt rounded"),
      REAL("scene.dt", scene.dt, 0, 100, true, "s", "navigation step Delta t (Table 6.1: 0.3)"),
      INT("scene.substeps", scene.substeps, 1, 100000, "1", "control substeps per navigation step; h = dt / substeps"),
      CHOICE("scene.integrator", scene.integrator, "zoh|rk4",
             "zoh: controller held over h, plant on its exact arc; rk4: continuous closed loop, RK4"),
      CHOICE("scene.backend", scene.backend, "cpu|gpu",
             "cpu: OpenMP/SIMD kernels; gpu: OpenGL 4.3 fp64 compute shaders, bitwise the cpu's (docs/gpu.md)"),

      INT("output.every", output.every, 1, 1e12, "1", "control substeps between rows of agents.csv"),
      BOOL("output.agents", output.agents, "write per-agent trajectories (agents.csv)"),
      INT("output.agents_max", output.agents_max, 1, 1e12, "1",
          "refuse to write agents.csv for more agents than this (format csv; guards the disk)"),
      CHOICE("output.format", output.format, "csv|hdf5",
             "per-agent trajectories as agents.csv, or agents.h5 (chunked, compressed; docs/robustness.md)"),
      INT("output.deflate", output.deflate, 0, 9, "1",
          "deflate level of agents.h5: 0 = uncompressed (fastest), 1 = about 1.6x smaller, about 2x the write time"),
      BOOL("output.plots", output.plots, "write PNG plots at the end of the run"),
      BOOL("output.estimates", output.estimates,
           "also store each agent's food and predator estimates (wf_x, wf_y, wp_x, wp_y) in agents.csv/agents.h5"),

      CHOICE("fleet.layout", fleet.layout, "lattice|list",
             "lattice: square lattice of fleet.count agents; list: [[agents]]"),
      INT("fleet.count", fleet.count, 1, 1e9, "1", "agents in the lattice (Table 6.1: 49)"),
      REAL("fleet.spacing", fleet.spacing, 0, 1e6, true, "m", "lattice spacing ([choice], docs/model-readings.md: r)"),
      REAL("fleet.origin_x", fleet.origin_x, -1e9, 1e9, false, "m", "x of the lattice's first corner"),
      REAL("fleet.origin_y", fleet.origin_y, -1e9, 1e9, false, "m", "y of the lattice's first corner"),
      REAL("fleet.jitter", fleet.jitter, 0, 1e6, false, "m",
           "half-width of the seeded uniform jitter of lattice positions"),
      REAL("fleet.heading_deg", fleet.heading_deg, -360, 360, false, "deg", "initial heading of lattice agents"),

      BOOL("navigation.enabled", navigation.enabled,
           "run the fish-prey navigation; false: each agent tracks its [[agents]] reference (s6.1)"),
      INT("navigation.n_max", navigation.n_max, 1, 32, "1", "max neighbours N_max besides the agent (Table 6.1: 6)"),
      REAL("navigation.range", navigation.range, 0, 1e6, true, "m", "communication range R (Table 6.1: 6)"),
      REAL("navigation.spacing", navigation.spacing, 0, 1e6, true, "m", "ideal spacing r of (4.19) (Table 6.1: 4)"),
      REAL("navigation.r_p", navigation.r_p, 0, 1e6, true, "m", "predator radius r_p (Table 6.1: 12)"),
      REAL("navigation.mu", navigation.mu, 0, 1, false, "1", "ATC step size mu of (4.4) (Table 6.1: 1)"),
      REAL("navigation.mu_v", navigation.mu_v, 0, 1, false, "1", "group-velocity step size mu_v of (4.23) [choice]"),
      REAL("navigation.alpha", navigation.alpha, 0, 1e6, false, "1", "weight alpha of (4.24) (Table 6.1: 1)"),
      REAL("navigation.beta", navigation.beta, 0, 1e6, false, "1", "weight beta of (4.24) (Table 6.1: 2)"),
      REAL("navigation.lambda", navigation.lambda, 0, 1, false, "1", "weight lambda of (4.24) (Table 6.1: 0.5)"),
      REAL("navigation.gamma", navigation.gamma, 0, 1e6, false, "1/s", "weight gamma of (4.24) (Table 6.1: 3)"),
      REAL("navigation.v_max", navigation.v_max, 0, 1e6, true, "m/s",
           "speed bound of the fish-prey velocity [choice]: 1"),
      REAL("navigation.reunion_range", navigation.reunion_range, 0, 1e6, false, "m",
           "search range of the reunion rule (4.14) [choice]: R (24 = 2 r_p was the old reading)"),
      REAL("navigation.food_softening", navigation.food_softening, 0, 1e6, false, "m",
           "(4.9) pull (w^f - x)/max(|w^f - x|, this) [choice]: 20 = the reach radius; 0 = unit vector"),
      CHOICE("navigation.weights", navigation.weights, "uniform|metropolis", "combination weights a_lk of (4.3)"),

      REAL("sensing.noise_u", sensing.noise_u, 0, 10, false, "1", "std dev of each component of n^u in (4.7) [choice]"),
      REAL("sensing.noise_d", sensing.noise_d, 0, 1e6, false, "m", "std dev of n^d in (4.7) [choice]"),

      REAL("food.x", food.x, -1e9, 1e9, false, "m", "food (target) x (Table 6.1: 118)"),
      REAL("food.y", food.y, -1e9, 1e9, false, "m", "food (target) y (Table 6.1: 118)"),
      REAL("food.reach_radius", food.reach_radius, 0, 1e9, true, "m",
           "an agent this close to the food has reached it (metrics)"),

      BOOL("predator.enabled", predator.enabled, "a predator chases the fleet (4.34)"),
      REAL("predator.x", predator.x, -1e9, 1e9, false, "m", "predator start x (Table 6.1: 50 or -30)"),
      REAL("predator.y", predator.y, -1e9, 1e9, false, "m", "predator start y (Table 6.1: 50 or -30)"),
      REAL("predator.theta_deg", predator.theta_deg, -360, 360, false, "deg", "predator start heading"),
      REAL("predator.speed_factor", predator.speed_factor, 0, 100, true, "1",
           "c of (4.34): predator speed c v_max [choice]: 1.5"),
      REAL("predator.capture_radius", predator.capture_radius, 0, 1e6, false, "m", "capture distance [choice]: 1"),
      BOOL("predator.remove_captured", predator.remove_captured, "captured agents leave the loop (else only counted)"),
      CHOICE("predator.target_estimate", predator.target_estimate, "atc|truth",
             "w^n of (4.34) [choice]: atc = the predator's own ATC (4.4) estimate of its target; truth = its position"),

      REAL("evasion.theta_c_deg", evasion.theta_c_deg, 0, 180, false, "deg", "evasion angle theta_c of (4.28)-(4.31)"),
      REAL("evasion.speed", evasion.speed, 0, 1e6, true, "m/s", "evasion speed v_e (the thesis's v~_d = 1)"),
      REAL("evasion.gamma2", evasion.gamma2, 0, 1e6, false, "1/s",
           "potential-field weight gamma_2 of (5.30) (Table 6.1: 0.8)"),
      CHOICE("evasion.heading", evasion.heading, "replan|fixed",
             "theta_d(t) of (4.25) [choice]: re-planned each step from the reference's point, or fixed at entry"),
      CHOICE("evasion.side_from", evasion.side_from, "truth|estimate",
             "theta_p of the side rule [choice]: predator's orientation (Assumption 4) or the estimate (4.33)"),
      REAL("evasion.exit_margin", evasion.exit_margin, 0, 1e6, false, "m",
           "hysteresis [choice]: an evading agent forages again at d_p >= r_p + this"),

      CHOICE("control.law", control.law, "backstepping|feedback_linearization", "tracking law: (5.12)/(5.31) or (5.2)"),
      REAL("control.k1", control.k1, 0, 1e6, true, "1/s", "backstepping gain k1 of (5.12), evasion (s6.1: 1)"),
      REAL("control.k2", control.k2, 0, 1e6, true, "1/m^2", "backstepping gain k2 of (5.12), evasion (s6.1: 20)"),
      REAL("control.k3", control.k3, 0, 1e6, true, "1/m", "backstepping gain k3 of (5.12), evasion (s6.1: 90)"),
      REAL("control.k4", control.k4, 0, 1e6, true, "1/s", "backstepping gain k4 of (5.31), foraging (s6.3: 0.5)"),
      REAL("control.k5", control.k5, 0, 1e6, true, "1/m^2", "backstepping gain k5 of (5.31), foraging (s6.3: 75)"),
      REAL("control.k6", control.k6, 0, 1e6, true, "1/m", "backstepping gain k6 of (5.31), foraging (s6.3: 20)"),
      REAL("control.a1", control.a1, 0, 1e6, true, "1/s", "feedback-linearisation gain a1 of (5.2) [choice]: 2"),
      REAL("control.a2", control.a2, 0, 1e6, true, "1/s^2", "feedback-linearisation gain a2 of (5.2) [choice]: 1"),
      REAL("control.a3", control.a3, 0, 1e6, true, "1/s", "feedback-linearisation gain a3 of (5.2) [choice]: 2"),
      REAL("control.a4", control.a4, 0, 1e6, true, "1/s^2", "feedback-linearisation gain a4 of (5.2) [choice]: 1"),
      CHOICE("control.fl_variant", control.fl_variant, "reference_velocity|literal",
             "FL feedback: with the reference's velocity [choice] or (5.10) literally"),
      REAL("control.fl_min_speed", control.fl_min_speed, 0, 1e6, true, "m/s",
           "FL singularity guard: |u1| below this stops the run with an error"),
      BOOL("control.limits", control.limits, "apply the input bounds of 5.4 (off in the s6.1 scenes)"),
      REAL("control.u1_max", control.u1_max, 0, 1e6, true, "m/s", "bound on |u1|"),
      REAL("control.u2_max", control.u2_max, 0, 1e6, true, "rad/s", "bound on |u2|"),
      REAL("control.du1_max", control.du1_max, 0, 1e9, true, "m/s^2", "bound on |du1/dt|"),
      REAL("control.du2_max", control.du2_max, 0, 1e9, true, "rad/s^2", "bound on |du2/dt|"),

      REAL("metrics.safety_distance", metrics.safety_distance, 0, 1e6, false, "m",
           "pairs closer than this are counted"),
      REAL("metrics.epsilon", metrics.epsilon, 0, 1e6, false, "m",
           "epsilon of (4.16)/(5.28): metrics count neighbour pairs within r +- this [choice]: 0.1 r"),
      INT("metrics.every", metrics.every, 1, 1e9, "1",
          "navigation steps between metrics.csv rows (t = 0 and the last step always); the summary covers those steps"),

      INT("video.width", video.width, 16, 7680, "px", "frame width"),
      INT("video.height", video.height, 16, 4320, "px", "frame height"),
      INT("video.fps", video.fps, 1, 240, "1/s", "frames per second of the video"),
      INT("video.frames_per_step", video.frames_per_step, 1, 1000, "1", "frames per navigation step"),
      CHOICE("video.camera", video.camera, "fixed|fit|follow|action",
             "fixed bounds, fit the fleet, follow its centroid, or follow the action (the predator and the agents near "
             "it, smoothed)"),
      REAL("video.xmin", video.xmin, -1e9, 1e9, false, "m", "left edge for camera = fixed"),
      REAL("video.xmax", video.xmax, -1e9, 1e9, false, "m", "right edge for camera = fixed"),
      REAL("video.ymin", video.ymin, -1e9, 1e9, false, "m", "bottom edge for camera = fixed"),
      REAL("video.ymax", video.ymax, -1e9, 1e9, false, "m", "top edge for camera = fixed"),
      BOOL("video.trails", video.trails, "draw fading trails"),
      INT("video.trail_length", video.trail_length, 1, 10000, "1", "frames a trail lasts"),
      BOOL("video.links", video.links, "draw neighbour links"),
      INT("video.msaa", video.msaa, 1, 16, "1", "multisample count of the framebuffer"),
      CHOICE(
          "video.color_by", video.color_by,
          "mode|speed|tracking_error|heading|food_estimate_error|predator_estimate_error",
          "agent colour: mode (legend), or on a colour bar speed u1, tracking error (norm of zx, zy), heading, or the "
          "distance of the food / predator estimate w^f / w^p from the truth (docs/rendering.md)"),
      REAL(
          "video.action_height", video.action_height, 0, 1e9, false, "m",
          "least height of the view for camera = action (0 = 4 r_p); more shows more of the fleet around the predator"),
      CHOICE("video.draw", video.draw, "auto|points|density",
             "agents as darts shrinking to points, a density field (agents per r^2, colour bar), or auto: density when "
             "agents are under ~2 px apart"),
  };
  return keys;
}

#undef SHOAL_KEY
#undef REAL
#undef INT
#undef BOOL
#undef TEXT
#undef CHOICE

const std::vector<AgentKeySpec>& agent_table() {
  static const std::vector<AgentKeySpec> keys = {
      {"x", &AgentInit::x, "m", "start x"},
      {"y", &AgentInit::y, "m", "start y"},
      {"theta_deg", &AgentInit::theta_deg, "deg", "start heading"},
      {"ref_x", &AgentInit::ref_x, "m", "reference start x_d"},
      {"ref_y", &AgentInit::ref_y, "m", "reference start y_d"},
      {"ref_theta_deg", &AgentInit::ref_theta_deg, "deg", "reference heading theta_d"},
      {"ref_v", &AgentInit::ref_v, "m/s", "reference speed v_d (s6.1: 1)"},
      {"ref_w", &AgentInit::ref_w, "rad/s", "reference turn rate w_d (s6.1: 0)"},
  };
  return keys;
}

std::string number_text(double v) {
  char buf[64];
  auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

// Integer keys show their bounds as integers (1000000000, not 1e+09).
std::string bound_text(const KeySpec& k, double v) {
  return k.type == KeyType::kInt ? std::to_string(static_cast<long long>(v)) : number_text(v);
}

// The i-th spelling of "a|b|c", or "" past the end.
std::string_view nth_choice(std::string_view choices, int i) {
  std::size_t start = 0;
  for (int j = 0; start <= choices.size(); ++j) {
    std::size_t bar = choices.find('|', start);
    if (bar == std::string_view::npos) bar = choices.size();
    if (j == i) return choices.substr(start, bar - start);
    start = bar + 1;
  }
  return {};
}

}  // namespace

std::span<const KeySpec> scene_keys() { return table(); }

const KeySpec* find_key(std::string_view key) {
  for (const KeySpec& k : table())
    if (k.key == key) return &k;
  return nullptr;
}

std::span<const AgentKeySpec> agent_keys() { return agent_table(); }

int choice_index(const KeySpec& k, std::string_view value) {
  for (int i = 0;; ++i) {
    const std::string_view c = nth_choice(k.choices, i);
    if (c.empty()) return -1;
    if (c == value) return i;
  }
}

void set_choice(const KeySpec& k, SceneParams& p, std::string_view value, const std::string& where) {
  const int i = choice_index(k, value);
  if (i < 0)
    throw SceneError(where + "must be one of " + std::string(k.choices) + ", got \"" + std::string(value) + "\"");
  *std::get<ChoiceRef>(k.field(p)).index = static_cast<std::uint8_t>(i);
}

std::string_view choice_name(std::string_view key, std::uint8_t index) {
  const KeySpec* k = find_key(key);
  return k ? nth_choice(k->choices, index) : std::string_view{};
}

namespace {

std::size_t edit_distance(std::string_view a, std::string_view b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diag = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diag + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diag = up;
    }
  }
  return row[b.size()];
}

}  // namespace

std::string did_you_mean(std::string_view key, bool sections) {
  std::vector<std::string> names;
  for (const KeySpec& k : table()) {
    std::string n(sections ? k.key.substr(0, k.key.find('.')) : k.key);
    if (names.empty() || names.back() != n) names.push_back(n);
  }
  // Close enough: a quarter of the name's length, 1 to 3 edits (k7 -> k1, contrl -> control).
  const std::size_t limit = std::clamp<std::size_t>(key.size() / 4, 1, 3);
  std::size_t best = limit + 1;
  std::vector<std::string> near;
  for (const std::string& n : names) {
    const std::size_t d = edit_distance(key, n);
    if (d < best) {
      best = d;
      near.clear();
    }
    if (d == best && near.size() < 3) near.push_back(n);
  }
  if (near.empty()) return {};
  std::string out = " (did you mean ";
  for (std::size_t i = 0; i < near.size(); ++i) {
    out += (i == 0 ? "" : i + 1 == near.size() ? " or " : ", ") + (sections ? "[" + near[i] + "]" : near[i]);
  }
  return out + "?)";
}

std::string range_problem(const KeySpec& k, double v) {
  if (!std::isfinite(v)) return "must be a finite number, got " + number_text(v);
  const bool low = k.lo_open ? !(v > k.lo) : !(v >= k.lo);
  if (low || v > k.hi) {
    std::string r = "must be in ";
    r += k.lo_open ? "(" : "[";
    r += bound_text(k, k.lo) + ", " + bound_text(k, k.hi) + "], got " + number_text(v);
    return r;
  }
  if (k.type == KeyType::kInt && std::trunc(v) != v) return "must be an integer, got " + number_text(v);
  return {};
}

std::string integer_range_problem(const KeySpec& k, std::int64_t v) {
  // Compared as integers: above 2^53 a double cannot tell 9007199254740993 from the bound
  // 9007199254740992 (the seed's documented maximum), so the double check let it through.
  const auto lo = static_cast<std::int64_t>(k.lo), hi = static_cast<std::int64_t>(k.hi);
  if (v < lo || v > hi)
    return "must be in [" + bound_text(k, k.lo) + ", " + bound_text(k, k.hi) + "], got " + std::to_string(v);
  return {};
}

std::string text_problem(const KeySpec& k, std::string_view v) {
  if (k.key == "scene.name") {
    // The name becomes the default output folder runs/<name>: no separators, no "..".
    bool ok = !v.empty() && v.size() <= 100 && v != "." && v != "..";
    for (char c : v)
      ok = ok && ((c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '.' || c == '_' ||
                  c == '-');
    if (!ok) return "must be 1 to 100 letters, digits, '.', '_' or '-' (not \".\" or \"..\")";
  }
  if (v.size() > 4096) return "longer than 4096 bytes";
  return {};
}

void set_from_string(const KeySpec& k, SceneParams& p, std::string_view value) {
  const std::string where = "--set " + std::string(k.key) + "=" + std::string(value) + ": ";
  // Overrides are kept one per line (checkpoints, run.json): no newline or other control character.
  for (const char c : value)
    if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f)
      throw SceneError(where + "control characters are not allowed");
  FieldRef f = k.field(p);
  switch (k.type) {
    case KeyType::kBool:
      if (value == "true")
        *std::get<bool*>(f) = true;
      else if (value == "false")
        *std::get<bool*>(f) = false;
      else
        throw SceneError(where + "expected true or false");
      return;
    case KeyType::kInt: {
      std::int64_t v = 0;
      auto r = std::from_chars(value.data(), value.data() + value.size(), v);
      if (r.ec == std::errc::result_out_of_range) throw SceneError(where + "integer out of range");
      if (r.ec != std::errc() || r.ptr != value.data() + value.size()) throw SceneError(where + "expected an integer");
      if (auto why = integer_range_problem(k, v); !why.empty()) throw SceneError(where + why);
      *std::get<std::int64_t*>(f) = v;
      return;
    }
    case KeyType::kReal: {
      double v = 0;
      auto r = std::from_chars(value.data(), value.data() + value.size(), v);
      if (r.ec == std::errc::result_out_of_range) throw SceneError(where + "number out of range");
      if (r.ec != std::errc() || r.ptr != value.data() + value.size()) throw SceneError(where + "expected a number");
      if (auto why = range_problem(k, v); !why.empty()) throw SceneError(where + why);
      *std::get<double*>(f) = v;
      return;
    }
    case KeyType::kString:
    case KeyType::kChoice: {
      std::string_view s = value;
      if (s.size() >= 2 && s.front() == '"' && s.back() == '"') s = s.substr(1, s.size() - 2);
      if (k.type == KeyType::kChoice) {
        if (choice_index(k, s) < 0) throw SceneError(where + "must be one of " + std::string(k.choices));
        set_choice(k, p, s, where);
        return;
      }
      if (auto why = text_problem(k, s); !why.empty()) throw SceneError(where + why);
      *std::get<std::string*>(f) = std::string(s);
      return;
    }
  }
}

std::string value_text(const KeySpec& k, SceneParams& p) {
  FieldRef f = k.field(p);
  switch (k.type) {
    case KeyType::kBool:
      return *std::get<bool*>(f) ? "true" : "false";
    case KeyType::kInt:
      return std::to_string(*std::get<std::int64_t*>(f));
    case KeyType::kReal:
      return number_text(*std::get<double*>(f));
    case KeyType::kChoice:
      return "\"" + std::string(nth_choice(k.choices, *std::get<ChoiceRef>(f).index)) + "\"";
    case KeyType::kString:
      break;
  }
  return "\"" + *std::get<std::string*>(f) + "\"";
}

std::string scene_reference_markdown() {
  std::ostringstream o;
  o << "# Scene reference\n\n"
       "Generated from `scene/scene_schema.cpp` by `shoal keys --markdown`; a test checks that this\n"
       "page matches the code. Every key is optional and has the default shown. Unknown keys,\n"
       "wrong types, out-of-range or non-finite values are errors naming the file, line and key.\n";
  SceneParams defaults;
  std::string section;
  for (const KeySpec& k : table()) {
    const std::string_view sec = k.key.substr(0, k.key.find('.'));
    if (sec != section) {
      section = std::string(sec);
      o << "\n## [" << section << "]\n\n| key | type | range | unit | default | meaning |\n|---|---|---|---|---|---|\n";
    }
    std::string type, range;
    switch (k.type) {
      case KeyType::kBool:
        type = "bool";
        break;
      case KeyType::kInt:
        type = "integer";
        break;
      case KeyType::kReal:
        type = "real";
        break;
      case KeyType::kString:
        type = "string";
        break;
      case KeyType::kChoice:
        type = "string";
        break;
    }
    if (k.type == KeyType::kInt || k.type == KeyType::kReal)
      range = std::string(k.lo_open ? "(" : "[") + bound_text(k, k.lo) + ", " + bound_text(k, k.hi) + "]";
    else if (k.type == KeyType::kChoice) {
      range = std::string(k.choices);
      for (std::size_t i = 0; (i = range.find('|', i)) != std::string::npos; i += 3) range.replace(i, 1, ", ");
    }
    o << "| `" << k.key.substr(k.key.find('.') + 1) << "` | " << type << " | " << range << " | " << k.unit << " | `"
      << value_text(k, defaults) << "` | " << k.doc << " |\n";
  }
  o << "\n## [[agents]]\n\nUsed when `fleet.layout = \"list\"`: one table per agent, every key required.\n\n"
       "| key | unit | meaning |\n|---|---|---|\n";
  for (const AgentKeySpec& a : agent_table()) o << "| `" << a.key << "` | " << a.unit << " | " << a.doc << " |\n";
  return o.str();
}

}  // namespace shoal::sim
