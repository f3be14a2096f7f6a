// libFuzzer target: bytes -> a checkpoint read back and put into a simulation of its scene
// (sim::parse_checkpoint, Checkpoint::scene, sim::restore_simulation), the path `shoal resume`
// takes. Each input is tried twice: as given (mostly refused by the magic, length or SHA-256
// check), and re-sealed, with the payload length and the SHA-256 made to fit, so that mutated
// records reach the record parser and the content checks. A CheckpointError is the expected
// outcome of bad input (one line naming the input); anything else is a bug.
#include <openssl/evp.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <string_view>

#include "io/checkpoint.hpp"
#include "sim/simulation.hpp"

using namespace shoal;

namespace {

[[noreturn]] void broken(const std::string& what) {
  std::fprintf(stderr, "fuzz_checkpoint: invariant broken: %s\n", what.c_str());
  std::abort();
}

void one(std::string_view bytes) {
  try {
    const sim::Checkpoint c = sim::parse_checkpoint(bytes, "fuzz.ckp");
    const sim::Scene s = c.scene("fuzz.ckp");
    // Restoring allocates the scene's fleet: keep the fuzzer's memory small.
    if (s.agent_count() > 20000) return;
    sim::Simulation sim(s);
    sim::restore_simulation(sim, c, "fuzz.ckp");
    if (sim.state().n != c.state.n) broken("restored fleet size differs from the checkpoint's");
  } catch (const sim::CheckpointError& e) {
    const std::string_view m = e.what();
    for (const char ch : m)
      if (static_cast<unsigned char>(ch) < 0x20 || ch == 0x7f) broken("control character in error: " + std::string(m));
    if (m.rfind("fuzz.ckp", 0) != 0) broken("error names no input: " + std::string(m));
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  one(bytes);
  constexpr std::size_t kHeader = 24, kDigest = 32;
  if (size < kHeader) return 0;
  // Re-sealed: header as given, payload = the rest less a trailing digest when there is room.
  std::string sealed(bytes.substr(0, size >= kHeader + kDigest ? size - kDigest : size));
  const std::uint64_t length = sealed.size() - kHeader;
  std::memcpy(sealed.data() + 16, &length, sizeof length);
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned int n = 0;
  EVP_Digest(sealed.data(), sealed.size(), digest, &n, EVP_sha256(), nullptr);
  sealed.append(reinterpret_cast<const char*>(digest), kDigest);
  one(sealed);
  return 0;
}
