// libFuzzer target: bytes -> a validated scene (sim::parse_scene), the path every scene file and
// --set value takes. Input: TOML text, optionally followed by a NUL byte and --set values
// separated by newlines. A SceneError is the expected outcome of bad input; anything else
// (another exception, a crash, a sanitizer report, a broken invariant below) is a bug.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>
#include <vector>

#include "scene/scene.hpp"
#include "scene/scene_schema.hpp"

using namespace shoal;

namespace {

[[noreturn]] void broken(const std::string& what) {
  std::fprintf(stderr, "fuzz_scene: invariant broken: %s\n", what.c_str());
  std::abort();
}

// A scene that validated must be consistent: at least one step and agent, and every key's value
// must survive the --set round trip (value_text, then set_from_string) unchanged. Except a string
// with a control character: a scene file may hold one (a multi-line description; the file is
// stored whole), --set refuses them by design (overrides are kept one per line).
void check_invariants(const sim::Scene& s) {
  if (s.steps() < 1) broken("fewer than one step");
  if (s.agent_count() < 1) broken("no agents");
  if (!(s.h() > 0) || !std::isfinite(s.h())) broken("non-positive control step");
  sim::SceneParams p = s.params;
  for (const sim::KeySpec& k : sim::scene_keys()) {
    const std::string text = sim::value_text(k, p);
    if (k.type == sim::KeyType::kString &&
        std::any_of(text.begin(), text.end(), [](char c) { return static_cast<unsigned char>(c) < 0x20 || c == 0x7f; }))
      continue;
    sim::SceneParams q = p;
    try {
      sim::set_from_string(k, q, text);
    } catch (const sim::SceneError& e) {
      broken(std::string(k.key) + " = " + text + " does not load back: " + e.what());
    }
    if (sim::value_text(k, q) != text) broken(std::string(k.key) + " changed in the --set round trip");
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  const std::size_t nul = bytes.find('\0');
  const std::string_view text = bytes.substr(0, nul);
  std::vector<std::string> sets;
  if (nul != std::string_view::npos) {
    std::string_view rest = bytes.substr(nul + 1);
    while (!rest.empty()) {
      const std::size_t end = rest.find_first_of(std::string_view("\n\0", 2));
      sets.emplace_back(rest.substr(0, end));
      if (end == std::string_view::npos) break;
      rest = rest.substr(end + 1);
    }
  }
  try {
    check_invariants(sim::parse_scene(text, "fuzz.toml", sets));
  } catch (const sim::SceneError& e) {
    // Expected for bad input; the message must be one line naming the input.
    const std::string_view m = e.what();
    for (const char c : m)
      if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) broken("control character in error: " + std::string(m));
    if (m.rfind("fuzz.toml", 0) != 0 && m.rfind("--set ", 0) != 0) broken("error names no input: " + std::string(m));
  }
  return 0;
}
