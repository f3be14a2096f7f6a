#include "sim/scene.hpp"

#include <openssl/evp.h>
#include <unistd.h>

#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>
#include <toml++/toml.h>

#include "sim/memory_estimate.hpp"
#include "sim/scene_schema.hpp"

namespace shoal::sim {
namespace {

std::string at(const std::string& origin, const toml::source_region& src) {
  if (src.begin.line == 0) return origin + ": ";
  return origin + ":" + std::to_string(src.begin.line) + ": ";
}

std::string sha256_hex(std::string_view bytes) {
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned int len = 0;
  EVP_Digest(bytes.data(), bytes.size(), digest, &len, EVP_sha256(), nullptr);
  static const char* hex = "0123456789abcdef";
  std::string out;
  for (unsigned int i = 0; i < len; ++i) {
    out += hex[digest[i] >> 4];
    out += hex[digest[i] & 15];
  }
  return out;
}

const char* node_type_name(const toml::node& n) {
  switch (n.type()) {
    case toml::node_type::table: return "a table";
    case toml::node_type::array: return "an array";
    case toml::node_type::string: return "a string";
    case toml::node_type::integer: return "an integer";
    case toml::node_type::floating_point: return "a float";
    case toml::node_type::boolean: return "a boolean";
    default: return "a date or time";
  }
}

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
      if (auto why = range_problem(k, static_cast<double>(v)); !why.empty()) throw SceneError(where + why);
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

std::int64_t Scene::steps() const {
  return static_cast<std::int64_t>(std::llround(params.scene.duration / params.scene.dt));
}

std::int64_t Scene::agent_count() const {
  return params.fleet.layout == Layout::kList ? static_cast<std::int64_t>(params.agents.size()) : params.fleet.count;
}

void check_scene(const SceneParams& p, const std::string& origin) {
  const std::string o = origin + ": ";
  if (p.fleet.layout == Layout::kList && p.agents.empty())
    throw SceneError(o + "fleet.layout = \"list\" needs at least one [[agents]] table");
  if (p.fleet.layout == Layout::kLattice && !p.agents.empty())
    throw SceneError(o + "[[agents]] given but fleet.layout = \"lattice\"; set fleet.layout = \"list\"");
  if (p.predator.enabled && !p.navigation.enabled)
    throw SceneError(o + "predator.enabled needs navigation.enabled");
  if (p.scene.integrator == Integrator::kRk4 && p.control.limits)
    throw SceneError(o + "control.limits needs scene.integrator = \"zoh\" (rate bounds are defined per held substep)");
  const double steps = std::round(p.scene.duration / p.scene.dt);
  if (steps < 1) throw SceneError(o + "scene.duration must be at least one scene.dt");
  if (steps > 1e9) throw SceneError(o + "scene.duration / scene.dt is more than 1e9 steps");
  if (p.scene.substeps % p.video.frames_per_step != 0)
    throw SceneError(o + "video.frames_per_step (" + std::to_string(p.video.frames_per_step) +
                     ") must divide scene.substeps (" + std::to_string(p.scene.substeps) + ")");
  if (p.video.camera == CameraMode::kFixed && (p.video.xmax <= p.video.xmin || p.video.ymax <= p.video.ymin))
    throw SceneError(o + "video.xmax/ymax must exceed video.xmin/ymin");
  const std::uint64_t need = estimated_memory_bytes(p);
  const std::uint64_t have =
      static_cast<std::uint64_t>(sysconf(_SC_PHYS_PAGES)) * static_cast<std::uint64_t>(sysconf(_SC_PAGE_SIZE));
  if (need > have)
    throw SceneError(o + "the fleet needs about " + std::to_string(need >> 20) + " MiB, more than this machine's " +
                     std::to_string(have >> 20) + " MiB");
  if (p.output.agents && p.output.format == OutputFormat::kCsv) {
    const std::uint64_t n = p.fleet.layout == Layout::kList ? p.agents.size() : static_cast<std::uint64_t>(p.fleet.count);
    if (n > static_cast<std::uint64_t>(p.output.agents_max))
      throw SceneError(o + "output.agents: the fleet has " + std::to_string(n) + " agents, more than output.agents_max = " +
                       std::to_string(p.output.agents_max) +
                       "; set output.format = \"hdf5\", output.agents = false or raise output.agents_max");
  }
}

namespace {

// Error messages quote the input (a TOML parser's "saw '...'", a value that is not allowed): keep
// them one line by escaping control characters (found by fuzz/fuzz_scene.cpp).
std::string one_line(std::string_view m) {
  std::string out;
  for (const char c : m) {
    const auto u = static_cast<unsigned char>(c);
    if (c == '\n') out += "\\n";
    else if (c == '\r') out += "\\r";
    else if (c == '\t') out += "\\t";
    else if (u < 0x20 || u == 0x7f) {
      static const char* hex = "0123456789abcdef";
      out += "\\x";
      out += hex[u >> 4];
      out += hex[u & 15];
    } else {
      out += c;
    }
  }
  return out;
}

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

Scene parse_scene_text(std::string_view text, const std::string& origin, const std::vector<std::string>& overrides) {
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
  for (const auto& [section, node] : root) {
    const std::string sec(section.str());
    if (sec == "agents") {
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
    if (!known_section) throw SceneError(at(origin, node.source()) + "[" + sec + "]: unknown section");
    for (const auto& [key, value] : *t) {
      const std::string full = sec + "." + std::string(key.str());
      const KeySpec* spec = find_key(full);
      if (!spec) throw SceneError(at(origin, value.source()) + full + ": unknown key");
      set_from_node(*spec, p, value, origin);
    }
  }
  for (const std::string& o : overrides) {
    const auto eq = o.find('=');
    if (eq == std::string::npos || eq == 0) throw SceneError("--set " + o + ": expected KEY=VALUE");
    const std::string key = o.substr(0, eq);
    const KeySpec* spec = find_key(key);
    if (!spec) throw SceneError("--set " + o + ": unknown key " + key);
    set_from_string(*spec, p, std::string_view(o).substr(eq + 1));
  }
  check_scene(p, origin);
  scene.sha256 = sha256_hex(text);
  scene.text = std::string(text);
  scene.origin = origin;
  scene.overrides = overrides;
  return scene;
}

}  // namespace

Scene load_scene(const std::filesystem::path& path, const std::vector<std::string>& overrides) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw SceneError(path.string() + ": cannot open scene file");
  std::ostringstream buf;
  buf << in.rdbuf();
  if (in.bad()) throw SceneError(path.string() + ": cannot read scene file");
  Scene s = parse_scene(buf.str(), path.string(), overrides);
  s.path = path;
  return s;
}

}  // namespace shoal::sim
