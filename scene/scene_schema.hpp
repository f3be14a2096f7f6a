#pragma once
// The scene schema: every key, its type, range, unit and meaning, in one table. Loading, --set,
// run.json and docs/scene-reference.md all read this table, so they cannot disagree.
#include <span>
#include <string>
#include <string_view>
#include <variant>

#include "scene/scene.hpp"

namespace shoal::sim {

/// Type of a scene key's value.
enum class KeyType { kBool, kInt, kReal, kString, kChoice };

/// A choice key's enum (underlying type std::uint8_t): its value is the index of its spelling in
/// KeySpec::choices.
struct ChoiceRef {
  std::uint8_t* index;
};

/// Where a key's value lives inside SceneParams.
using FieldRef = std::variant<bool*, std::int64_t*, double*, std::string*, ChoiceRef>;

/// One scene key.
struct KeySpec {
  std::string_view key;  ///< dotted name, "section.key"
  KeyType type;
  double lo, hi;             ///< inclusive range for kInt and kReal (finite always required)
  bool lo_open;              ///< lower bound exclusive (> lo instead of >= lo)
  std::string_view choices;  ///< kChoice: allowed values separated by '|'
  std::string_view unit;     ///< SI unit or "1" for dimensionless, "" for text and flags
  std::string_view doc;      ///< one line: what it is, the thesis equation or table it comes from
  FieldRef (*field)(SceneParams&);
};

/// All scalar scene keys, in documentation order.
std::span<const KeySpec> scene_keys();

/// The spec of a dotted key, or nullptr.
const KeySpec* find_key(std::string_view key);

/// One per-agent key of [[agents]] (all reals).
struct AgentKeySpec {
  std::string_view key;
  double AgentInit::*field;
  std::string_view unit, doc;
};

/// The keys of one [[agents]] entry.
std::span<const AgentKeySpec> agent_keys();

/// The index of `value` among a choice key's spellings, or -1.
int choice_index(const KeySpec& k, std::string_view value);

/// Stores a choice by its spelling; throws SceneError("<where>must be one of a|b, got \"x\"").
void set_choice(const KeySpec& k, SceneParams& p, std::string_view value, const std::string& where);

/// The spelling of a choice enum value of key `key` ("zoh" for Integrator::kZoh).
std::string_view choice_name(std::string_view key, std::uint8_t index);

/// The known keys nearest to a mistyped one (edit distance, at most three), as a message tail:
/// " (did you mean control.k1?)", or "" when none is close. With `sections`, [section] names instead.
std::string did_you_mean(std::string_view key, bool sections = false);

/// Checks a number against a key's range; returns "" when fine, else the reason ("must be > 0").
std::string range_problem(const KeySpec& k, double value);

/// Checks an integer against a kInt key's range exactly (as integers, not doubles); "" when fine.
std::string integer_range_problem(const KeySpec& k, std::int64_t value);

/// Checks a text value against its key's rule (scene.name: a safe folder name; scene.description:
/// at most 4096 bytes); returns "" when fine, else the reason.
std::string text_problem(const KeySpec& k, std::string_view value);

/// Parses a --set value for key k and stores it; throws SceneError("--set key=value: reason").
void set_from_string(const KeySpec& k, SceneParams& p, std::string_view value);

/// A key's current value as TOML-like text ("0.3", "true", "\"zoh\"").
std::string value_text(const KeySpec& k, SceneParams& p);

/// Writes docs/scene-reference.md's text: one table per section with type, range, unit, default.
std::string scene_reference_markdown();

}  // namespace shoal::sim
