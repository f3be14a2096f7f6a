#include "sweep/sweep_plan.hpp"
#include "scene/toml_names.hpp"

#include <toml++/toml.h>
#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

#include "core/input_file.hpp"
#include "core/sha256.hpp"
#include "scene/scene_schema.hpp"
#include "sim/memory_estimate.hpp"

namespace shoal::sim {
namespace {

namespace fs = std::filesystem;

std::string at(const std::string& origin, const toml::node& n) {
  const auto& b = n.source().begin;
  return b.line == 0 ? origin + ": " : origin + ":" + std::to_string(b.line) + ": ";
}

const char* type_name(const toml::node& n) { return toml_type_name(n, "a list"); }

std::string shortest(double v) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

bool choice_ok(std::string_view choices, std::string_view v) {
  for (std::size_t s = 0; s <= choices.size();) {
    std::size_t e = choices.find('|', s);
    if (e == std::string_view::npos) e = choices.size();
    if (choices.substr(s, e - s) == v) return true;
    s = e + 1;
  }
  return false;
}

// A TOML value checked against scene key k exactly as a scene file's value would be (type, range,
// choices, text rules); returns {--set text, label}. `where` is "file:line: name: ".
std::pair<std::string, std::string> checked_value(const KeySpec& k, const toml::node& n, const std::string& where) {
  auto wrong = [&](const char* want) { return PlanError(where + "expected " + want + ", got " + type_name(n)); };
  switch (k.type) {
    case KeyType::kBool: {
      if (!n.is_boolean()) throw wrong("true or false");
      const std::string t = *n.value<bool>() ? "true" : "false";
      return {t, t};
    }
    case KeyType::kInt: {
      if (!n.is_integer()) throw wrong("an integer");
      const std::int64_t v = *n.value<std::int64_t>();
      if (auto why = range_problem(k, static_cast<double>(v)); !why.empty()) throw PlanError(where + why);
      return {std::to_string(v), std::to_string(v)};
    }
    case KeyType::kReal: {
      if (!n.is_number()) throw wrong("a number");
      const double v = *n.value<double>();
      if (auto why = range_problem(k, v); !why.empty()) throw PlanError(where + why);
      return {shortest(v), shortest(v)};
    }
    case KeyType::kString:
    case KeyType::kChoice: {
      if (!n.is_string()) throw wrong("a string");
      const std::string v = *n.value<std::string>();
      if (k.type == KeyType::kChoice && !choice_ok(k.choices, v))
        throw PlanError(where + "must be one of " + std::string(k.choices) + ", got \"" + v + "\"");
      if (auto why = text_problem(k, v); !why.empty()) throw PlanError(where + why);
      for (char c : v)
        if (c == '\n' || c == '\r' || c == ',' || c == '"')
          throw PlanError(where + "a varied text may not hold a newline, comma or double quote");
      return {"\"" + v + "\"", v};
    }
  }
  return {};
}

// The leaves of a table whose nested tables spell scene keys ([grid] predator.speed_factor = [...],
// [grid.predator] speed_factor = [...] and "predator.speed_factor" = [...] are the same key),
// in file order (toml++ keeps a table sorted by key).
struct Leaf {
  std::string key;
  const toml::node* node;
};

void flatten(const toml::table& t, const std::string& prefix, std::vector<Leaf>& out) {
  for (const auto& [k, v] : t) {
    const std::string name = prefix.empty() ? std::string(k.str()) : prefix + "." + std::string(k.str());
    if (const toml::table* sub = v.as_table())
      flatten(*sub, name, out);
    else
      out.push_back({name, &v});
  }
}

std::vector<Leaf> leaves(const toml::table& t) {
  std::vector<Leaf> out;
  flatten(t, "", out);
  std::stable_sort(out.begin(), out.end(), [](const Leaf& a, const Leaf& b) {
    const auto &x = a.node->source().begin, &y = b.node->source().begin;
    return x.line != y.line ? x.line < y.line : x.column < y.column;
  });
  return out;
}

// The spec of a key that a plan may set or vary.
const KeySpec& plan_key(const std::string& section, const Leaf& leaf, const std::string& origin) {
  const std::string where = at(origin, *leaf.node) + section + "." + leaf.key + ": ";
  const KeySpec* k = find_key(leaf.key);
  if (!k) throw PlanError(where + "not a scene key (see shoal keys)");
  if (k->key == "scene.seed") throw PlanError(where + "give the seeds as sweep.seeds");
  return *k;
}

// A list of values of a [grid] or [zip] key.
VariedKey read_list(const std::string& section, const Leaf& leaf, const std::string& origin) {
  const KeySpec& k = plan_key(section, leaf, origin);
  const std::string name = section + "." + leaf.key;
  const toml::array* arr = leaf.node->as_array();
  if (!arr)
    throw PlanError(at(origin, *leaf.node) + name + ": expected a list of values, got " + type_name(*leaf.node));
  if (arr->empty()) throw PlanError(at(origin, *leaf.node) + name + ": empty list");
  VariedKey v;
  v.key = std::string(k.key);
  v.zipped = section == "zip";
  std::set<std::string> seen;
  for (std::size_t i = 0; i < arr->size(); ++i) {
    const toml::node& e = *arr->get(i);
    const std::string where = at(origin, e) + name + "[" + std::to_string(i) + "]: ";
    auto [text, label] = checked_value(k, e, where);
    if (!seen.insert(text).second) throw PlanError(where + "value " + label + " given twice");
    v.values.push_back(std::move(text));
    v.labels.push_back(std::move(label));
  }
  return v;
}

std::vector<std::int64_t> read_seeds(const toml::node& n, const std::string& origin) {
  const KeySpec& seed_key = *find_key("scene.seed");
  std::vector<std::int64_t> seeds;
  if (const toml::table* t = n.as_table()) {
    // seeds = { first = 1, count = 8 }
    const toml::node* first = t->get("first");
    const toml::node* count = t->get("count");
    for (const auto& [k, v] : *t)
      if (k.str() != "first" && k.str() != "count")
        throw PlanError(at(origin, v) + "sweep.seeds." + std::string(k.str()) + ": unknown key (first, count)");
    if (!first || !count) throw PlanError(at(origin, n) + "sweep.seeds: needs first and count");
    if (!first->is_integer()) throw PlanError(at(origin, *first) + "sweep.seeds.first: expected an integer");
    if (!count->is_integer()) throw PlanError(at(origin, *count) + "sweep.seeds.count: expected an integer");
    const std::int64_t f = *first->value<std::int64_t>(), c = *count->value<std::int64_t>();
    if (c < 1 || c > kMaxSweepMembers)
      throw PlanError(at(origin, *count) + "sweep.seeds.count: must be in [1, " + std::to_string(kMaxSweepMembers) +
                      "], got " + std::to_string(c));
    for (std::int64_t s : {f, f + c - 1})
      if (auto why = range_problem(seed_key, static_cast<double>(s)); !why.empty())
        throw PlanError(at(origin, *first) + "sweep.seeds: seed " + why);
    for (std::int64_t i = 0; i < c; ++i) seeds.push_back(f + i);
    return seeds;
  }
  const toml::array* arr = n.as_array();
  if (!arr)
    throw PlanError(at(origin, n) + "sweep.seeds: expected a list of integers or { first, count }, got " +
                    type_name(n));
  if (arr->empty()) throw PlanError(at(origin, n) + "sweep.seeds: empty list");
  std::set<std::int64_t> seen;
  for (std::size_t i = 0; i < arr->size(); ++i) {
    const toml::node& e = *arr->get(i);
    const std::string where = at(origin, e) + "sweep.seeds[" + std::to_string(i) + "]: ";
    if (!e.is_integer()) throw PlanError(where + "expected an integer, got " + type_name(e));
    const std::int64_t s = *e.value<std::int64_t>();
    if (auto why = range_problem(seed_key, static_cast<double>(s)); !why.empty()) throw PlanError(where + why);
    if (!seen.insert(s).second) throw PlanError(where + "seed " + std::to_string(s) + " given twice");
    seeds.push_back(s);
  }
  return seeds;
}

}  // namespace

std::string member_name(std::int64_t index, std::int64_t members) {
  const int width = std::max<int>(4, static_cast<int>(std::to_string(std::max<std::int64_t>(members - 1, 0)).size()));
  std::string digits = std::to_string(index);
  return "member-" +
         std::string(static_cast<std::size_t>(std::max<int>(0, width - static_cast<int>(digits.size()))), '0') + digits;
}

std::string point_label(const SweepPlan& plan, const SweepMember& m) {
  std::string s;
  for (std::size_t i = 0; i < plan.varied.size(); ++i) s += (i ? ", " : "") + plan.varied[i].key + "=" + m.labels[i];
  return s;
}

namespace {

// Messages quote the plan's text: keep them one line (as sim::parse_scene does).
std::string one_line(std::string_view m) { return escape_control(m); }

SweepPlan parse_plan_text(std::string_view text, const std::string& origin, const fs::path& dir);

}  // namespace

SweepPlan parse_sweep_plan(std::string_view text, const std::string& origin, const fs::path& dir) {
  try {
    return parse_plan_text(text, origin, dir);
  } catch (const PlanError& e) {
    throw PlanError(one_line(e.what()));
  } catch (const SceneError& e) {
    throw SceneError(one_line(e.what()));
  }
}

namespace {

SweepPlan parse_plan_text(std::string_view text, const std::string& origin, const fs::path& dir) {
  toml::table root;
  try {
    root = toml::parse(text, origin);
  } catch (const toml::parse_error& e) {
    const auto& b = e.source().begin;
    throw PlanError(origin + ":" + std::to_string(b.line) + ":" + std::to_string(b.column) +
                    ": TOML syntax error: " + std::string(e.description()));
  }
  SweepPlan plan;
  plan.text = std::string(text);
  plan.sha256 = sha256_hex(text);
  plan.name = fs::path(origin).stem().string();
  for (const auto& [key, node] : root) {
    const std::string k(key.str());
    if (k != "sweep" && k != "set" && k != "grid" && k != "zip")
      throw PlanError(at(origin, node) + k + ": unknown key (a plan has [sweep], [set], [grid] and [zip])");
    if (!node.is_table()) throw PlanError(at(origin, node) + k + ": expected a table ([" + k + "])");
  }
  const toml::table* sweep = root["sweep"].as_table();
  if (!sweep) throw PlanError(origin + ": [sweep]: missing (it names the base scene and the seeds)");

  // [sweep]
  const toml::node* scene_node = nullptr;
  const toml::node* seeds_node = nullptr;
  for (const auto& [key, v] : *sweep) {
    const std::string k(key.str());
    const std::string where = at(origin, v) + "sweep." + k + ": ";
    if (k == "scene") {
      if (!v.is_string()) throw PlanError(where + "expected a string (the base scene file), got " + type_name(v));
      scene_node = &v;
    } else if (k == "seeds") {
      seeds_node = &v;
    } else if (k == "name") {
      if (!v.is_string()) throw PlanError(where + "expected a string, got " + type_name(v));
      plan.name = *v.value<std::string>();
      if (auto why = text_problem(*find_key("scene.name"), plan.name); !why.empty()) throw PlanError(where + why);
    } else if (k == "checkpoint_every") {
      if (!v.is_integer()) throw PlanError(where + "expected an integer, got " + type_name(v));
      plan.checkpoint_every = *v.value<std::int64_t>();
      if (plan.checkpoint_every < 1 || plan.checkpoint_every > 1000000000000)
        throw PlanError(where + "must be in [1, 1000000000000], got " + std::to_string(plan.checkpoint_every));
    } else {
      throw PlanError(where + "unknown key (scene, seeds, name, checkpoint_every)");
    }
  }
  if (!scene_node) throw PlanError(at(origin, *sweep) + "sweep.scene: missing (the base scene file)");
  if (!seeds_node) throw PlanError(at(origin, *sweep) + "sweep.seeds: missing (a list of seeds, or { first, count })");
  plan.seeds = read_seeds(*seeds_node, origin);
  const fs::path scene_rel = *scene_node->value<std::string>();
  plan.scene = scene_rel.is_absolute() ? scene_rel : dir / scene_rel;
  {
    std::error_code ec;
    if (!fs::is_regular_file(plan.scene, ec))
      throw PlanError(at(origin, *scene_node) + "sweep.scene: " + plan.scene.string() + ": no such scene file");
  }

  // [set], [grid], [zip]
  std::set<std::string> used;
  auto claim = [&](const std::string& section, const Leaf& leaf, const KeySpec& k) {
    if (!used.insert(std::string(k.key)).second)
      throw PlanError(at(origin, *leaf.node) + section + "." + leaf.key + ": " + std::string(k.key) +
                      " is already set or varied in this plan");
  };
  if (const toml::table* set = root["set"].as_table()) {
    for (const Leaf& leaf : leaves(*set)) {
      const KeySpec& k = plan_key("set", leaf, origin);
      claim("set", leaf, k);
      const std::string where = at(origin, *leaf.node) + "set." + leaf.key + ": ";
      if (leaf.node->is_array()) throw PlanError(where + "a list: vary it in [grid] or [zip]; [set] takes one value");
      plan.fixed.push_back(std::string(k.key) + "=" + checked_value(k, *leaf.node, where).first);
    }
  }
  if (const toml::table* grid = root["grid"].as_table()) {
    for (const Leaf& leaf : leaves(*grid)) {
      claim("grid", leaf, plan_key("grid", leaf, origin));
      plan.varied.push_back(read_list("grid", leaf, origin));
    }
  }
  std::size_t zip_len = 0;
  std::string zip_first;
  if (const toml::table* zip = root["zip"].as_table()) {
    for (const Leaf& leaf : leaves(*zip)) {
      claim("zip", leaf, plan_key("zip", leaf, origin));
      VariedKey v = read_list("zip", leaf, origin);
      if (zip_first.empty()) {
        zip_first = leaf.key;
        zip_len = v.values.size();
      } else if (v.values.size() != zip_len) {
        throw PlanError(at(origin, *leaf.node) + "zip." + leaf.key + ": " + std::to_string(v.values.size()) +
                        " values, but zip." + zip_first + " has " + std::to_string(zip_len) +
                        " (zipped lists have equal lengths)");
      }
      plan.varied.push_back(std::move(v));
    }
  }

  // Expansion: the grid axes as nested loops in file order (the last varies fastest), the zipped
  // lists as one more, innermost axis, and the seeds innermost of all.
  std::vector<std::size_t> sizes;
  for (const VariedKey& v : plan.varied)
    if (!v.zipped) sizes.push_back(v.values.size());
  if (zip_len > 0) sizes.push_back(zip_len);
  double points = 1;
  for (std::size_t s : sizes) points *= static_cast<double>(s);
  const double members = points * static_cast<double>(plan.seeds.size());
  if (members > static_cast<double>(kMaxSweepMembers))
    throw PlanError(origin + ": the plan expands to " + shortest(members) + " members, more than " +
                    std::to_string(kMaxSweepMembers));
  plan.points = static_cast<std::int64_t>(points);

  const Scene base = load_scene(plan.scene);  // its own errors name the scene file and line
  std::vector<std::size_t> digit(sizes.size(), 0);
  for (std::int64_t point = 0; point < plan.points; ++point) {
    // Mixed-radix digits of the point, the last axis fastest.
    std::int64_t rest = point;
    for (std::size_t a = sizes.size(); a-- > 0;) {
      digit[a] = static_cast<std::size_t>(rest % static_cast<std::int64_t>(sizes[a]));
      rest /= static_cast<std::int64_t>(sizes[a]);
    }
    SweepMember m;
    m.point = point;
    std::vector<std::string> overrides = plan.fixed;
    std::size_t axis = 0;
    for (const VariedKey& v : plan.varied) {
      const std::size_t i = v.zipped ? digit.back() : digit[axis++];
      m.labels.push_back(v.labels[i]);
      overrides.push_back(v.key + "=" + v.values[i]);
    }
    // The point's scene must resolve (cross-key checks); the seed cannot change that.
    try {
      check_sizes(parse_scene(base.text, base.origin, overrides));
    } catch (const SceneError& e) {
      throw PlanError(origin + ": point " + std::to_string(point) + " (" +
                      (plan.varied.empty() ? std::string("no varied keys") : point_label(plan, m)) + "): " + e.what());
    }
    for (const std::int64_t seed : plan.seeds) {
      SweepMember s = m;
      s.index = static_cast<std::int64_t>(plan.members.size());
      s.seed = seed;
      s.overrides = overrides;
      s.overrides.push_back("scene.seed=" + std::to_string(seed));
      plan.members.push_back(std::move(s));
    }
  }
  return plan;
}

}  // namespace

SweepPlan load_sweep_plan(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw PlanError(path.string() + ": cannot open plan file");
  std::ostringstream buf;
  buf << in.rdbuf();
  if (in.bad()) throw PlanError(path.string() + ": cannot read plan file");
  SweepPlan plan = parse_sweep_plan(buf.str(), path.string(), path.parent_path());
  plan.path = path;
  return plan;
}

}  // namespace shoal::sim
