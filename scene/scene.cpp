#include "scene/scene.hpp"
#include "scene/toml_names.hpp"

#include <unistd.h>

#include <toml++/toml.h>
#include <algorithm>
#include <cmath>
#include <initializer_list>
#include <limits>

#include "core/input_file.hpp"
#include "core/sha256.hpp"
#include "scene/scene_schema.hpp"

namespace shoal::sim {
namespace {

std::string at(const std::string& origin, const toml::source_region& src) {
  if (src.begin.line == 0) return origin + ": ";
  return origin + ":" + std::to_string(src.begin.line) + ": ";
}

const char* node_type_name(const toml::node& n) { return toml_type_name(n); }

// Stores a TOML value into the key's field, with the type and range checks of the schema.
void set_from_node(const KeySpec& k, SceneParams& p, const toml::node& n, const std::string& origin) {
  const std::string where = at(origin, n.source()) + std::string(k.key) + ": ";
  FieldRef f = k.field(p);
  auto wrong = [&](const char* want) { return SceneError(where + "expected " + want + ", got " + node_type_name(n)); };
  switch (k.type) {
    case KeyType::kBool:
      if (!n.is_boolean()) throw wrong("true or false");
      *std::get<bool*>(f) = *n.value<bool>();
      return;
    case KeyType::kInt: {
      if (!n.is_integer()) throw wrong("an integer");
      const std::int64_t v = *n.value<std::int64_t>();
      if (auto why = integer_range_problem(k, v); !why.empty()) throw SceneError(where + why);
      *std::get<std::int64_t*>(f) = v;
      return;
    }
    case KeyType::kReal: {
      if (!n.is_number()) throw wrong("a number");
      const double v = *n.value<double>();
      if (auto why = range_problem(k, v); !why.empty()) throw SceneError(where + why);
      *std::get<double*>(f) = v;
      return;
    }
    case KeyType::kString:
    case KeyType::kChoice: {
      if (!n.is_string()) throw wrong("a string");
      const std::string v = *n.value<std::string>();
      if (k.type == KeyType::kChoice) return set_choice(k, p, v, where);
      if (auto why = text_problem(k, v); !why.empty()) throw SceneError(where + why);
      *std::get<std::string*>(f) = v;
      return;
    }
  }
}

void read_agents(const toml::node& node, SceneParams& p, const std::string& origin) {
  const toml::array* arr = node.as_array();
  if (!arr) throw SceneError(at(origin, node.source()) + "agents: expected an array of tables ([[agents]])");
  std::size_t index = 0;
  for (const toml::node& item : *arr) {
    const std::string name = "agents[" + std::to_string(index) + "]";
    const toml::table* t = item.as_table();
    if (!t) throw SceneError(at(origin, item.source()) + name + ": expected a table");
    AgentInit a;
    for (const AgentKeySpec& spec : agent_keys()) {
      const toml::node* v = t->get(spec.key);
      if (!v) throw SceneError(at(origin, item.source()) + name + "." + std::string(spec.key) + ": missing");
    }
    for (const auto& [key, v] : *t) {
      const AgentKeySpec* spec = nullptr;
      for (const AgentKeySpec& s : agent_keys())
        if (s.key == key.str()) spec = &s;
      const std::string where = at(origin, v.source()) + name + "." + std::string(key.str()) + ": ";
      if (!spec) throw SceneError(where + "unknown key");
      if (!v.is_number()) throw SceneError(where + "expected a number, got " + node_type_name(v));
      const double x = *v.value<double>();
      if (!std::isfinite(x)) throw SceneError(where + "must be a finite number");
      if (std::fabs(x) > 1e9) throw SceneError(where + "must be within [-1e9, 1e9]");
      a.*(spec->field) = x;
    }
    p.agents.push_back(a);
    ++index;
  }
}

}  // namespace

std::int64_t navigation_steps(const SceneParams& p) {
  return static_cast<std::int64_t>(std::llround(p.scene.duration / p.scene.dt));
}

std::int64_t agent_count(const SceneParams& p) {
  return p.fleet.layout == Layout::kList ? static_cast<std::int64_t>(p.agents.size()) : p.fleet.count;
}

void check_scene(const SceneParams& p, const std::string& origin) { check_scene(p, origin, KeyLocations{}); }

std::string key_location(const KeyLocations& where, const std::string& origin,
                         std::initializer_list<std::string_view> keys) {
  // A cross-key refusal names where the first of its keys that was given is: "file:line: " for
  // a key of the file, "--set key=value: " for an override, the file alone when all are defaults.
  for (std::string_view k : keys) {
    auto it = where.find(std::string(k));
    if (it != where.end()) return it->second + ": ";
  }
  return origin + ": ";
}

void check_scene(const SceneParams& p, const std::string& origin, const KeyLocations& where) {
  auto at_key = [&](std::initializer_list<std::string_view> keys) { return key_location(where, origin, keys); };
  if (p.fleet.layout == Layout::kList && p.agents.empty())
    throw SceneError(at_key({"fleet.layout"}) + "fleet.layout = \"list\" needs at least one [[agents]] table");
  if (p.fleet.layout == Layout::kLattice && !p.agents.empty())
    throw SceneError(at_key({"agents", "fleet.layout"}) +
                     "[[agents]] given but fleet.layout = \"lattice\"; set fleet.layout = \"list\"");
  // Without navigation a predator only flies past (s6.1, Fig. 6.1): straight along its start heading.
  if (p.scene.integrator == Integrator::kRk4 && p.control.limits)
    throw SceneError(at_key({"control.limits", "scene.integrator"}) +
                     "control.limits needs scene.integrator = \"zoh\" (rate bounds are defined per held substep)");
  const double steps = std::round(p.scene.duration / p.scene.dt);
  if (steps < 1)
    throw SceneError(at_key({"scene.duration", "scene.dt"}) + "scene.duration must be at least one scene.dt");
  if (steps > 1e9)
    throw SceneError(at_key({"scene.duration", "scene.dt"}) + "scene.duration / scene.dt is more than 1e9 steps");
  if (p.scene.substeps % p.video.frames_per_step != 0)
    throw SceneError(at_key({"video.frames_per_step", "scene.substeps"}) + "video.frames_per_step (" +
                     std::to_string(p.video.frames_per_step) + ") must divide scene.substeps (" +
                     std::to_string(p.scene.substeps) + ")");
  // The renderer refuses empty bounds whatever the camera (render/camera.cpp): so does validate.
  if (p.video.xmax <= p.video.xmin || p.video.ymax <= p.video.ymin)
    throw SceneError(at_key({"video.xmax", "video.xmin", "video.ymax", "video.ymin", "video.camera"}) +
                     "video.xmax/ymax must exceed video.xmin/ymin");
  // The encoder needs an even frame (yuv420p); refused here so that validate and run agree.
  if (p.video.width % 2 != 0 || p.video.height % 2 != 0)
    throw SceneError(at_key({"video.width", "video.height"}) + "video.width and video.height must be even (got " +
                     std::to_string(p.video.width) + "x" + std::to_string(p.video.height) + ")");
}

namespace {

// Error messages quote the input (a TOML parser's "saw '...'", a value that is not allowed): keep
// them one line by escaping control characters (found by fuzz/fuzz_scene.cpp).
std::string one_line(std::string_view m) { return escape_control(m); }

Scene parse_scene_text(std::string_view text, const std::string& origin, const std::vector<std::string>& overrides);

}  // namespace

Scene parse_scene(std::string_view text, const std::string& origin, const std::vector<std::string>& overrides) {
  try {
    return parse_scene_text(text, origin, overrides);
  } catch (const SceneError& e) {
    throw SceneError(one_line(e.what()));
  }
}

namespace {

// Bounds on the shape of the text, checked before toml++ parses it: its parser recurses once per
// part of a dotted key and per nested array or inline table, so a 40,000-part key overflowed the
// stack. Strings and comments are skipped; between two of = , [ ] { } and a newline there are
// fewer than kMaxKeyParts dots and at most kMaxToken characters (every key of the schema has 2 parts).
constexpr int kMaxKeyParts = 16;
constexpr int kMaxNesting = 32;
constexpr std::size_t kMaxToken = 1024;

void check_toml_shape(std::string_view t, const std::string& origin) {
  std::size_t line = 1, token = 0;
  int dots = 0, depth = 0;
  auto fail = [&](const std::string& why) { throw SceneError(origin + ":" + std::to_string(line) + ": " + why); };
  for (std::size_t i = 0; i < t.size(); ++i) {
    const char c = t[i];
    if (c == '#') {  // a comment, to the end of the line
      while (i + 1 < t.size() && t[i + 1] != '\n') ++i;
      continue;
    }
    if (c == '"' || c == '\'') {
      const std::string_view triple = c == '"' ? std::string_view("\"\"\"") : std::string_view("'''");
      const bool multi = t.substr(i, 3) == triple;
      const bool escapes = c == '"';
      i += multi ? 3 : 1;
      for (; i < t.size(); ++i) {
        if (t[i] == '\n') {
          if (!multi) break;  // unterminated: toml++ reports it
          ++line;
        } else if (escapes && t[i] == '\\') {
          if (i + 1 < t.size() && t[i + 1] == '\n') ++line;
          ++i;
        } else if (t[i] == c && (!multi || t.substr(i, 3) == triple)) {
          if (multi) {
            i += 2;
            while (i + 1 < t.size() && t[i + 1] == c) ++i;  // up to two more quotes belong to the string
          }
          break;
        }
      }
      if (i < t.size() && t[i] == '\n') {  // an unterminated string ended the line
        ++line;
        dots = 0;
      }
      token = 0;
      continue;
    }
    switch (c) {
      case '\n':
        ++line;
        [[fallthrough]];
      case '=':
      case ',':
        dots = 0;
        token = 0;
        continue;
      case '[':
      case '{':
        if (++depth > kMaxNesting)
          fail("arrays, tables or inline tables nested more than " + std::to_string(kMaxNesting) +
               " deep (not parsed)");
        dots = 0;
        token = 0;
        continue;
      case ']':
      case '}':
        depth = std::max(depth - 1, 0);
        dots = 0;
        token = 0;
        continue;
      case '.':
        if (++dots >= kMaxKeyParts)
          fail("a dotted key with more than " + std::to_string(kMaxKeyParts) + " parts (not parsed)");
        break;
      default:
        break;
    }
    if (c != ' ' && c != '\t' && ++token > kMaxToken)
      fail("a key or bare value longer than " + std::to_string(kMaxToken) + " characters (not parsed)");
  }
}

// "file:line" of a node (the file alone when toml++ has no line for it).
std::string line_of(const std::string& origin, const toml::source_region& src) {
  if (src.begin.line == 0) return origin;
  return origin + ":" + std::to_string(src.begin.line);
}

Scene parse_scene_text(std::string_view text, const std::string& origin, const std::vector<std::string>& overrides) {
  check_toml_shape(text, origin);
  toml::table root;
  try {
    root = toml::parse(text, origin);
  } catch (const toml::parse_error& e) {
    const auto& b = e.source().begin;
    throw SceneError(origin + ":" + std::to_string(b.line) + ":" + std::to_string(b.column) +
                     ": TOML syntax error: " + std::string(e.description()));
  }
  Scene scene;
  SceneParams& p = scene.params;
  KeyLocations where;  // key -> "file:line" or "--set key=value", for the cross-key checks
  for (const auto& [section, node] : root) {
    const std::string sec(section.str());
    if (sec == "agents") {
      where["agents"] = line_of(origin, node.source());
      read_agents(node, p, origin);
      continue;
    }
    const toml::table* t = node.as_table();
    if (!t) {
      throw SceneError(at(origin, node.source()) + sec +
                       (find_key("scene." + sec) ? ": keys belong in a [section]" : ": unknown section"));
    }
    bool known_section = false;
    for (const KeySpec& k : scene_keys()) known_section = known_section || k.key.starts_with(sec + ".");
    if (!known_section)
      throw SceneError(at(origin, node.source()) + "[" + sec + "]: unknown section" + did_you_mean(sec, true));
    for (const auto& [key, value] : *t) {
      const std::string full = sec + "." + std::string(key.str());
      const KeySpec* spec = find_key(full);
      if (!spec) throw SceneError(at(origin, value.source()) + full + ": unknown key" + did_you_mean(full));
      set_from_node(*spec, p, value, origin);
      where[full] = line_of(origin, value.source());
    }
  }
  for (const std::string& o : overrides) {
    // --set values are stored in checkpoints one per line: a control character (a newline above
    // all) is refused here, when the run starts, instead of breaking its resume.
    if (has_control_character(o)) throw SceneError("--set " + o + ": control characters are not allowed");
    const auto eq = o.find('=');
    if (eq == std::string::npos || eq == 0) throw SceneError("--set " + o + ": expected KEY=VALUE");
    const std::string key = o.substr(0, eq);
    const KeySpec* spec = find_key(key);
    if (!spec) throw SceneError("--set " + o + ": unknown key " + key + did_you_mean(key));
    set_from_string(*spec, p, std::string_view(o).substr(eq + 1));
    where[key] = "--set " + o;
  }
  // A key the scene would silently ignore is an error, like a typo.
  if (p.fleet.layout == Layout::kList) {
    for (const auto& [key, loc] : where)
      if (key.starts_with("fleet.") && key != "fleet.layout")
        throw SceneError(loc + ": " + key +
                         ": does not apply to fleet.layout = \"list\" (the fleet is the [[agents]] "
                         "tables); remove it or use fleet.layout = \"lattice\"");
  }
  check_scene(p, origin, where);
  scene.sha256 = sha256_hex(text);
  scene.text = std::string(text);
  scene.origin = origin;
  scene.overrides = overrides;
  scene.where = std::move(where);
  return scene;
}

}  // namespace

Scene load_scene(const std::filesystem::path& path, const std::vector<std::string>& overrides) {
  const std::string name = path.string();
  if (const std::string why = path_problem("scene", name); !why.empty()) throw SceneError(why);
  std::string text;
  try {
    text = read_input_file(path, "scene file", kSceneFileLimit);
  } catch (const InputFileError& e) {
    throw SceneError(e.what());
  }
  // An empty file (or one of blanks and comments only) would silently run the all-defaults scene.
  bool any = false;
  for (std::size_t i = 0; i < text.size() && !any; ++i) {
    if (text[i] == '#') {
      while (i < text.size() && text[i] != '\n') ++i;
    } else if (text[i] != ' ' && text[i] != '\t' && text[i] != '\n' && text[i] != '\r') {
      any = true;
    }
  }
  if (!any) throw SceneError(name + ": scene file is empty (no keys; the all-defaults scene is not run)");
  Scene s = parse_scene(text, name, overrides);
  s.path = path;
  return s;
}

}  // namespace shoal::sim
