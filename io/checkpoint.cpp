#include "io/checkpoint.hpp"

#include <openssl/evp.h>
#include <sys/random.h>

#include <cerrno>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <type_traits>

#include "core/input_file.hpp"
#include "core/output.hpp"
#include "core/sha256.hpp"
#include "scene/scene_schema.hpp"
#include "shoal/version.hpp"
#include "sim/simulation.hpp"

namespace shoal::sim {

namespace fs = std::filesystem;

namespace {

std::vector<double> predator_fields(const PredatorState& q) {
  std::vector<double> v;
  PredatorState::for_each_field(q, [&](const ColumnInfo&, const double& x) { v.push_back(x); });
  return v;
}

void set_predator_fields(PredatorState& q, const std::vector<double>& v) {
  std::size_t i = 0;
  PredatorState::for_each_field(q, [&](const ColumnInfo&, double& x) { x = v[i++]; });
}

static_assert(std::endian::native == std::endian::little, "checkpoints are little-endian");
static_assert(std::is_trivially_copyable_v<StepMetrics>);
// A field added to PredatorState must be added to predator_fields below (and this size).
static_assert(sizeof(PredatorState) == 15 * 8, "PredatorState changed: update the checkpoint");
static_assert(sizeof(kernels::TrackingError) == 3 * sizeof(double));

constexpr char kMagic[8] = {'S', 'H', 'O', 'A', 'L', 'C', 'K', 'P'};
constexpr std::size_t kHeader = 8 + 4 + 4 + 8;  // magic, version, reserved, payload length
constexpr std::size_t kDigest = 32;             // SHA-256 of everything before it

bool is_hex(std::string_view s, std::size_t digits) {
  return s.size() == digits &&
         std::all_of(s.begin(), s.end(), [](char c) { return (c >= '0' && c <= '9') || (c >= 'a' && c <= 'f'); });
}

void sha256(std::string_view bytes, unsigned char out[kDigest]) {
  unsigned int len = 0;
  EVP_Digest(bytes.data(), bytes.size(), out, &len, EVP_sha256(), nullptr);
}

// Records: u16 name length, name, u64 value length, value bytes.
class Writer {
 public:
  void raw(std::string_view name, const void* p, std::size_t n) {
    const auto len = static_cast<std::uint16_t>(name.size());
    const std::uint64_t size = n;
    out_.append(reinterpret_cast<const char*>(&len), sizeof len);
    out_.append(name);
    out_.append(reinterpret_cast<const char*>(&size), sizeof size);
    out_.append(static_cast<const char*>(p), n);
  }
  template <class T>
  void scalar(std::string_view name, const T& v) {
    static_assert(std::is_trivially_copyable_v<T>);
    raw(name, &v, sizeof v);
  }
  void text(std::string_view name, std::string_view s) { raw(name, s.data(), s.size()); }
  template <class C>
  void array(std::string_view name, const C& c) {
    raw(name, c.data(), c.size() * sizeof(typename C::value_type));
  }
  std::string& bytes() { return out_; }

 private:
  std::string out_;
};

class Reader {
 public:
  Reader(std::string_view payload, const fs::path& file) : file_(file) {
    std::size_t at = 0;
    auto take = [&](std::size_t n) {
      if (payload.size() - at < n) throw error("record runs past the end of the payload");
      std::string_view v = payload.substr(at, n);
      at += n;
      return v;
    };
    while (at < payload.size()) {
      std::uint16_t len = 0;
      std::memcpy(&len, take(sizeof len).data(), sizeof len);
      const std::string name(take(len));
      std::uint64_t size = 0;
      std::memcpy(&size, take(sizeof size).data(), sizeof size);
      if (size > payload.size()) throw error("record " + name + " runs past the end of the payload");
      if (!records_.emplace(name, take(static_cast<std::size_t>(size))).second)
        throw error("record " + name + " appears twice");
    }
  }
  CheckpointError error(const std::string& why) const {
    // Record names come from the file: escaped, so that the message stays one line.
    return CheckpointError(escape_control(file_.string() + ": not a usable checkpoint: " + why));
  }
  bool has(const std::string& name) const { return records_.count(name) != 0; }
  std::string_view get(const std::string& name) const {
    auto it = records_.find(name);
    if (it == records_.end()) throw error("missing record " + name + " (written by another version of shoal?)");
    used_.emplace(name);
    return it->second;
  }
  template <class T>
  T scalar(const std::string& name) const {
    const std::string_view v = get(name);
    if (v.size() != sizeof(T)) throw error("record " + name + " has the wrong size");
    T out;
    std::memcpy(&out, v.data(), sizeof out);
    return out;
  }
  std::string text(const std::string& name) const { return std::string(get(name)); }
  // Copies an array record into c, which must already hold `count` elements (count = -1: any).
  template <class C>
  void array(const std::string& name, C& c, std::size_t count) const {
    using T = typename C::value_type;
    const std::string_view v = get(name);
    if (v.size() % sizeof(T) != 0) throw error("record " + name + " has the wrong size");
    const std::size_t n = v.size() / sizeof(T);
    if (count != static_cast<std::size_t>(-1) && n != count)
      throw error("column " + name + " has " + std::to_string(n) + " entries, the scene needs " +
                  std::to_string(count));
    c.resize(n);
    if (n) std::memcpy(c.data(), v.data(), v.size());
  }
  // Every record must have been read: an unknown one means another build wrote the file.
  void check_all_used() const {
    for (const auto& [name, v] : records_)
      if (!used_.count(name)) throw error("unknown record " + name + " (written by another version of shoal?)");
  }

 private:
  fs::path file_;
  std::map<std::string, std::string_view> records_;
  mutable std::set<std::string> used_;
};

}  // namespace

void RunTotals::add(const StepMetrics& m) {
  if (!std::isnan(m.min_pair_dist)) min_pair_dist = std::min(min_pair_dist, m.min_pair_dist);
  if (!std::isnan(m.min_predator_dist)) min_predator_dist = std::min(min_predator_dist, m.min_predator_dist);
  max_components = std::max(max_components, m.components);
  if (reach_time < 0 && m.reach_fraction >= 0.9) reach_time = m.t;
  last = m;
}

std::string parameter_lines(const Scene& scene) {
  SceneParams p = scene.params;
  std::string out;
  for (const KeySpec& k : scene_keys()) out += std::string(k.key) + "=" + value_text(k, p) + "\n";
  char buf[64];
  for (std::size_t i = 0; i < p.agents.size(); ++i) {
    for (const AgentKeySpec& a : agent_keys()) {
      std::snprintf(buf, sizeof buf, "%a", p.agents[i].*(a.field));
      out += "agents[" + std::to_string(i) + "]." + std::string(a.key) + "=" + buf + "\n";
    }
  }
  return out;
}

std::string checkpoint_bytes(const Simulation& sim, const RunTotals& progress, const std::string& command_line) {
  const Scene& scene = sim.scene();
  Writer w;
  w.text("scene.text", scene.text);
  w.text("scene.origin", scene.origin);
  w.text("scene.sha256", scene.sha256);
  std::string sets;
  for (const std::string& o : scene.overrides) sets += o + '\n';
  w.text("scene.overrides", sets);
  w.text("scene.parameters", parameter_lines(scene));
  w.text("build.git_revision", kGitRevision);
  w.text("run.command_line", command_line);
  w.scalar("sim.substep", sim.substep_index());
  w.scalar("sim.captures", sim.captures());
  const FleetState& st = sim.state();
  w.scalar("state.n", static_cast<std::uint64_t>(st.n));
  FleetState::for_each_column(
      st, [&](const ColumnInfo& c, const auto& col) { w.array("column." + std::string(c.name), col); });
  const std::uint8_t active = st.predator.active ? 1 : 0;
  w.scalar("predator.active", active);
  w.array("predator.fields", predator_fields(st.predator));
  w.scalar("predator.target", st.predator.target);
  if (sim.scene().params.navigation.enabled) {
    const NeighborLists nb = sim.backend().neighbors();
    w.array("navigator.neighbors", nb.ids);
    w.array("navigator.counts", nb.counts);
  }
  w.scalar("run.min_pair_dist", progress.min_pair_dist);
  w.scalar("run.min_predator_dist", progress.min_predator_dist);
  w.scalar("run.max_components", progress.max_components);
  w.scalar("run.reach_time", progress.reach_time);
  w.scalar("run.last_metrics", progress.last);
  w.scalar("run.wall_seconds", progress.wall_seconds);
  w.scalar("run.samples", static_cast<std::uint64_t>(progress.samples.size()));
  for (std::size_t i = 0; i < progress.samples.size(); ++i)
    w.array("run.sample." + std::to_string(i), progress.samples[i]);
  w.text("run.id", progress.run_id);
  w.scalar("run.outputs", static_cast<std::uint64_t>(progress.outputs.size()));
  for (std::size_t i = 0; i < progress.outputs.size(); ++i) {
    w.text("output." + std::to_string(i) + ".name", progress.outputs[i].name);
    w.scalar("output." + std::to_string(i) + ".length", progress.outputs[i].length);
    w.text("output." + std::to_string(i) + ".sha256", progress.outputs[i].sha256);
  }

  const std::string& payload = w.bytes();
  std::string out(kMagic, sizeof kMagic);
  const std::uint32_t version = kCheckpointVersion, reserved = 0;
  const std::uint64_t length = payload.size();
  out.append(reinterpret_cast<const char*>(&version), sizeof version);
  out.append(reinterpret_cast<const char*>(&reserved), sizeof reserved);
  out.append(reinterpret_cast<const char*>(&length), sizeof length);
  out += payload;
  unsigned char digest[kDigest];
  sha256(out, digest);
  out.append(reinterpret_cast<const char*>(digest), kDigest);
  return out;
}

void write_checkpoint(const fs::path& path, const Simulation& sim, const RunTotals& progress,
                      const std::string& command_line) {
  write_file_atomic(path, checkpoint_bytes(sim, progress, command_line));
}

Checkpoint parse_checkpoint(std::string_view bytes, const fs::path& file) {
  const std::string f = file.string();
  if (bytes.size() < sizeof kMagic || std::memcmp(bytes.data(), kMagic, sizeof kMagic) != 0)
    throw CheckpointError(f + ": not a shoal checkpoint (wrong magic bytes)");
  if (bytes.size() < kHeader + kDigest) throw CheckpointError(f + ": checkpoint is truncated");
  std::uint32_t version = 0;
  std::memcpy(&version, bytes.data() + 8, sizeof version);
  if (version != kCheckpointVersion)
    throw CheckpointError(f + ": checkpoint format version " + std::to_string(version) + ", this shoal reads version " +
                          std::to_string(kCheckpointVersion));
  std::uint64_t length = 0;
  std::memcpy(&length, bytes.data() + 16, sizeof length);
  if (length != bytes.size() - kHeader - kDigest)
    throw CheckpointError(f + ": checkpoint is truncated or has trailing bytes (payload length " +
                          std::to_string(length) + ", file has " + std::to_string(bytes.size()) + " bytes)");
  unsigned char digest[kDigest];
  sha256(bytes.substr(0, kHeader + length), digest);
  if (std::memcmp(digest, bytes.data() + kHeader + length, kDigest) != 0)
    throw CheckpointError(f + ": checkpoint checksum mismatch (the file is corrupt)");

  const Reader r(bytes.substr(kHeader, static_cast<std::size_t>(length)), file);
  Checkpoint c;
  c.scene_text = r.text("scene.text");
  c.scene_origin = r.text("scene.origin");
  c.scene_sha256 = r.text("scene.sha256");
  std::istringstream sets(r.text("scene.overrides"));
  for (std::string line; std::getline(sets, line);) c.overrides.push_back(line);
  c.parameters = r.text("scene.parameters");
  c.git_revision = r.text("build.git_revision");
  c.command_line = r.text("run.command_line");
  c.substep = r.scalar<std::int64_t>("sim.substep");
  c.captures = r.scalar<std::int64_t>("sim.captures");
  if (c.substep < 0 || c.captures < 0) throw r.error("negative counters");
  const auto n = r.scalar<std::uint64_t>("state.n");
  if (n > (1ull << 32)) throw r.error("implausible agent count " + std::to_string(n));
  c.state.n = static_cast<std::size_t>(n);
  FleetState::for_each_column(c.state, [&](const ColumnInfo& col, auto& v) {
    r.array("column." + std::string(col.name), v, static_cast<std::size_t>(-1));
    // A column holds one entry per agent (or none: navigation columns of a tracking scene).
    if (v.size() != n && !v.empty())
      throw r.error("column " + std::string(col.name) + " has " + std::to_string(v.size()) + " entries for " +
                    std::to_string(n) + " agents");
  });
  c.state.predator.active = r.scalar<std::uint8_t>("predator.active") != 0;
  std::vector<double> pf;
  r.array("predator.fields", pf, predator_fields(c.state.predator).size());
  set_predator_fields(c.state.predator, pf);
  c.state.predator.target = r.scalar<std::int64_t>("predator.target");
  if (r.has("navigator.neighbors")) {
    r.array("navigator.neighbors", c.neighbors, static_cast<std::size_t>(-1));
    r.array("navigator.counts", c.neighbor_counts, static_cast<std::size_t>(-1));
  }
  RunTotals& p = c.progress;
  p.min_pair_dist = r.scalar<double>("run.min_pair_dist");
  p.min_predator_dist = r.scalar<double>("run.min_predator_dist");
  p.max_components = r.scalar<std::int64_t>("run.max_components");
  p.reach_time = r.scalar<double>("run.reach_time");
  p.last = r.scalar<StepMetrics>("run.last_metrics");
  p.wall_seconds = r.scalar<double>("run.wall_seconds");
  const auto samples = r.scalar<std::uint64_t>("run.samples");
  if (samples > 1000) throw r.error("implausible sample count");
  p.samples.resize(static_cast<std::size_t>(samples));
  for (std::size_t i = 0; i < p.samples.size(); ++i)
    r.array("run.sample." + std::to_string(i), p.samples[i], static_cast<std::size_t>(-1));
  p.run_id = r.text("run.id");
  if (!is_hex(p.run_id, 32)) throw r.error("the run id is not 32 hex digits");
  const auto outputs = r.scalar<std::uint64_t>("run.outputs");
  if (outputs > 1000) throw r.error("implausible output count");
  for (std::uint64_t i = 0; i < outputs; ++i) {
    const std::string k = "output." + std::to_string(i);
    p.outputs.push_back({r.text(k + ".name"), r.scalar<std::uint64_t>(k + ".length"), r.text(k + ".sha256")});
    const std::string& name = p.outputs.back().name;
    if (name != "agents.csv" && name != "agents.h5" && name != "metrics.csv" && name != "predator.csv")
      throw r.error("unknown output " + name);
    for (std::size_t j = 0; j + 1 < p.outputs.size(); ++j)
      if (p.outputs[j].name == name) throw r.error("output " + name + " recorded twice");
    if (!is_hex(p.outputs.back().sha256, 64)) throw r.error("output " + name + " has no valid SHA-256");
  }
  r.check_all_used();
  return c;
}

Checkpoint read_checkpoint(const fs::path& path) {
  // A regular file no larger than this machine's memory (a checkpoint linked to /dev/zero, a
  // FIFO or a folder is refused at once, never read without limit or waited on).
  std::string bytes;
  try {
    bytes = read_input_file(path, "checkpoint", physical_memory_bytes());
  } catch (const InputFileError& e) {
    std::error_code ec;
    if (!fs::exists(fs::symlink_status(path, ec)))
      throw CheckpointError(path.string() + ": no checkpoint (the run completed, or never wrote one)");
    throw CheckpointError(e.what());
  }
  return parse_checkpoint(bytes, path);
}

Scene Checkpoint::scene(const fs::path& file, const std::string& backend) const {
  Scene s;
  try {
    s = parse_scene(scene_text, scene_origin, overrides);
  } catch (const SceneError& e) {
    throw CheckpointError(file.string() + ": its scene no longer loads in this build: " + e.what());
  }
  s.path = scene_origin;
  if (s.sha256 != scene_sha256) throw CheckpointError(file.string() + ": scene text does not match its SHA-256");
  if (parameter_lines(s) != parameters)
    throw CheckpointError(file.string() + ": the scene resolves to other parameters in this build (schema changed)");
  if (!backend.empty()) {
    // Another backend gives the same bits: it becomes one more override (the last one wins), so
    // the checkpoints the continuation writes name it and resolve to their own parameters.
    std::vector<std::string> sets;
    for (const std::string& o : overrides)
      if (o.rfind("scene.backend=", 0) != 0) sets.push_back(o);
    sets.push_back("scene.backend=" + backend);
    s = parse_scene(scene_text, scene_origin, sets);
    s.path = scene_origin;
  }
  return s;
}

std::uint64_t Checkpoint::output(const fs::path& file, std::string_view name) const {
  return output_state(file, name).length;
}

const OutputState& Checkpoint::output_state(const fs::path& file, std::string_view name) const {
  for (const OutputState& o : progress.outputs)
    if (o.name == name) return o;
  throw CheckpointError(file.string() + ": records no length for output " + std::string(name));
}

std::string new_run_id() {
  std::uint8_t bits[16];
  std::size_t got = 0;
  while (got < sizeof bits) {
    const ssize_t n = ::getrandom(bits + got, sizeof bits - got, 0);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) throw OutputError(std::string("cannot make a run id: getrandom: ") + std::strerror(errno));
    got += static_cast<std::size_t>(n);
  }
  return hex_bytes(bits, sizeof bits);
}

void restore_simulation(Simulation& sim, const Checkpoint& c, const fs::path& file) {
  const std::string f = file.string() + ": checkpoint does not fit its scene: ";
  const FleetState& st = sim.state();
  if (c.state.n != st.n)
    throw CheckpointError(f + std::to_string(c.state.n) + " agents, the scene has " + std::to_string(st.n));
  if (!sim.clock().at_step_start(c.substep)) throw CheckpointError(f + "not at a navigation-step boundary");
  if (sim.clock().step_of(c.substep) > sim.clock().steps) throw CheckpointError(f + "past the end of the run");
  // Every column of the checkpoint has the length this scene's columns have.
  std::vector<std::size_t> sizes;
  FleetState::for_each_column(st, [&](const ColumnInfo&, const auto& col) { sizes.push_back(col.size()); });
  std::size_t i = 0;
  FleetState::for_each_column(c.state, [&](const ColumnInfo& col, const auto& v) {
    if (v.size() != sizes[i])
      throw CheckpointError(f + "column " + std::string(col.name) + " has " + std::to_string(v.size()) +
                            " entries, the scene needs " + std::to_string(sizes[i]));
    ++i;
  });
  // Contents, not only sizes (a record can have a valid SHA-256 and still be wrong): modes,
  // capture flags, the predator's target and every neighbour index must be in range.
  for (std::size_t k = 0; k < c.state.n && k < c.state.mode.size(); ++k)
    if (c.state.mode[k] > 2)
      throw CheckpointError(f + "agent " + std::to_string(k) + " has mode " + std::to_string(c.state.mode[k]));
  for (std::size_t k = 0; k < c.state.caught.size(); ++k)
    if (c.state.caught[k] > 1)
      throw CheckpointError(f + "agent " + std::to_string(k) + " has a capture flag of " +
                            std::to_string(c.state.caught[k]));
  if (c.state.predator.target < -1 || c.state.predator.target >= static_cast<std::int64_t>(st.n))
    throw CheckpointError(f + "the predator's target " + std::to_string(c.state.predator.target) + " is no agent");
  for (const auto& e : c.progress.samples)
    if (e.size() > st.n) throw CheckpointError(f + "more error samples than agents");
  if (c.state.predator.active != st.predator.active) throw CheckpointError(f + "predator presence differs");
  const NeighborLists nb = sim.backend().neighbors();
  if (c.neighbors.size() != nb.ids.size() || c.neighbor_counts.size() != nb.counts.size())
    throw CheckpointError(f + (nb.ids.empty() ? "has neighbour lists but the scene has no navigation"
                                              : "neighbour lists have the wrong size"));
  const auto n_max = static_cast<std::size_t>(sim.scene().params.navigation.n_max);
  for (std::size_t k = 0; k < c.neighbor_counts.size(); ++k) {
    if (c.neighbor_counts[k] > n_max)
      throw CheckpointError(f + "agent " + std::to_string(k) + " has " + std::to_string(c.neighbor_counts[k]) +
                            " neighbours, more than navigation.n_max");
    for (std::size_t j = 0; j < n_max && k * n_max + j < c.neighbors.size(); ++j) {
      const std::int32_t v = c.neighbors[k * n_max + j];
      if (v < -1 || v >= static_cast<std::int32_t>(st.n) || (j < c.neighbor_counts[k] && v < 0))
        throw CheckpointError(f + "agent " + std::to_string(k) + " has a neighbour " + std::to_string(v) +
                              " that is no agent");
    }
  }
  sim.restore(c.state, c.neighbors, c.neighbor_counts, c.substep, c.captures);
}

}  // namespace shoal::sim
