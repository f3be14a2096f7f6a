#pragma once
// The frame chain of agents.h5 (see verify_hdf5_trajectory, io/trajectory_writer.hpp): what binds
// a checkpoint to the file's frames. c0 = SHA-256("shoal agents.h5 frames"), c(k+1) =
// SHA-256(c(k), t, step, frame k of every per-agent dataset in order). The state is 32 bytes, so a
// child process that verified a file can hand it back, and a resume goes on from it.
#include <array>
#include <cstddef>
#include <cstdint>
#include <string>

#include "core/sha256.hpp"

namespace shoal::sim {

using Chain = std::array<std::uint8_t, 32>;

/// c0.
Chain chain_start();

/// The next link: the frame's t and step, then its row of every per-agent dataset, in order;
/// row(d) gives (bytes, size) of dataset d's row for d in [2, datasets) (0 and 1 are /t, /step).
template <class Row>
Chain chain_next(const Chain& c, double t, std::int64_t step, std::size_t datasets, Row row) {
  Sha256 h;
  h.update(c.data(), c.size());
  h.update(&t, sizeof t);
  h.update(&step, sizeof step);
  for (std::size_t d = 2; d < datasets; ++d) {
    const auto [p, n] = row(d);
    h.update(p, n);
  }
  return h.digest();
}

/// 64 hex digits.
std::string chain_hex(const Chain& c);

/// The chain of 64 hex digits; false if `hex` is not one.
bool chain_of_hex(const std::string& hex, Chain& out);

}  // namespace shoal::sim
