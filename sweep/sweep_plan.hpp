#pragma once
// Sweep plans: an ensemble of runs of one base scene over seeds and parameter grids (cartesian
// product) or zipped lists of any scene keys, read from TOML and checked like a scene before any
// member starts (format: docs/sweeps.md). `shoal sweep` (sweep/sweep.cpp) runs the members.
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "scene/scene.hpp"

namespace shoal::sim {

/// A plan problem: one line naming the plan file, the line and the key (exit code 2, as a scene's).
class PlanError : public SceneError {
 public:
  using SceneError::SceneError;
};

/// Most members a plan may expand to.
inline constexpr std::int64_t kMaxSweepMembers = 100000;

/// One varied scene key and its values.
struct VariedKey {
  std::string key;                  ///< scene key, "section.key"
  std::vector<std::string> values;  ///< each value as `--set` takes it (sim::value_text; strings quoted)
  std::vector<std::string> labels;  ///< each value as runs.csv shows it (strings unquoted)
  bool zipped = false;              ///< from [zip] (varied together with the other zipped keys), else a [grid] axis
};

/// One member of a sweep: one parameter point and one seed.
struct SweepMember {
  std::int64_t index = 0;              ///< 0-based; the folder is member_name(index)
  std::int64_t point = 0;              ///< parameter point (members of one point differ only by seed)
  std::int64_t seed = 0;               ///< scene.seed of the member
  std::vector<std::string> labels;     ///< label of each varied key's value, in SweepPlan::varied order
  std::vector<std::string> overrides;  ///< every `--set KEY=VALUE` of the member: [set], varied keys, scene.seed
};

/// A loaded, validated, expanded plan.
struct SweepPlan {
  std::filesystem::path path;         ///< the plan file
  std::string text;                   ///< its bytes
  std::string sha256;                 ///< SHA-256 of its bytes, hex
  std::string name;                   ///< sweep.name (default: the plan file's stem)
  std::filesystem::path scene;        ///< base scene, resolved against the plan file's folder
  std::vector<std::string> fixed;     ///< [set]: overrides given to every member, "key=value"
  std::vector<std::int64_t> seeds;    ///< sweep.seeds, in the plan's order
  std::vector<VariedKey> varied;      ///< [grid] axes then [zip] keys, each in file order
  std::int64_t checkpoint_every = 0;  ///< sweep.checkpoint_every (0: members checkpoint only when stopped)
  std::int64_t points = 0;            ///< parameter points: product of the grid sizes times the zip length
  std::vector<SweepMember> members;   ///< points x seeds, seeds varying fastest
};

/// Reads, validates and expands a plan file. Every member's scene (base scene, [set], its varied
/// values and seed) is resolved and checked. Throws PlanError (or the base scene's SceneError)
/// with one line naming the file, the line and the key.
SweepPlan load_sweep_plan(const std::filesystem::path& path);

/// The same from text; `origin` names it in messages, relative scene paths resolve against `dir`.
SweepPlan parse_sweep_plan(std::string_view text, const std::string& origin, const std::filesystem::path& dir);

/// Folder name of member `index` of a plan of `members` members: member-0007 (at least 4 digits).
std::string member_name(std::int64_t index, std::int64_t members);

/// The varied values of a point as "key=value, key=value" (for messages and plot labels).
std::string point_label(const SweepPlan& plan, const SweepMember& m);

}  // namespace shoal::sim
