#pragma once
// What a refusal calls a TOML value's type ("expected a float, got a string"): one wording for
// scene files (scene/scene.cpp) and sweep plans (sweep/sweep_plan.cpp).
#include <toml++/toml.h>

namespace shoal::sim {

/// "a table", "a string", ... for n's type; `array` names an array ("an array" in a scene, "a list"
/// in a plan, where arrays are the lists of values swept over).
inline const char* toml_type_name(const toml::node& n, const char* array = "an array") {
  switch (n.type()) {
    case toml::node_type::table:
      return "a table";
    case toml::node_type::array:
      return array;
    case toml::node_type::string:
      return "a string";
    case toml::node_type::integer:
      return "an integer";
    case toml::node_type::floating_point:
      return "a float";
    case toml::node_type::boolean:
      return "a boolean";
    default:
      return "a date or time";
  }
}

}  // namespace shoal::sim
