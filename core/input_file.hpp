#pragma once
// Reading what a user hands us (scenes, checkpoints, fonts, plans) and checking the paths they
// name: only regular files below a size limit are read (a directory, FIFO, device or /dev/zero is
// refused at once, never read without limit, never waited on), and a path with a control
// character is refused before anything is created (it would break the line-based formats and the
// scripts that name it). docs/robustness.md.
#include <cstdint>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <string_view>

namespace shoal::sim {

/// An input file that cannot be read as one; what() is one line naming the file and the reason.
class InputFileError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Largest scene file read (64 MiB: a million [[agents]] tables; larger fleets use the lattice).
inline constexpr std::uint64_t kSceneFileLimit = 64ull << 20;
/// Largest font file read (64 MiB; DejaVu Sans is 0.7 MiB).
inline constexpr std::uint64_t kFontFileLimit = 64ull << 20;

/// Reads the whole of `path`, which must be a regular file of at most `limit` bytes (`what`
/// names it in messages: "scene file", "checkpoint"). Opened non-blocking, so a FIFO is refused
/// instead of waited on; the type and size are taken from the opened descriptor (no race with a
/// rename). Throws InputFileError ("PATH: WHAT is a directory, not a file", "... larger than").
std::string read_input_file(const std::filesystem::path& path, std::string_view what, std::uint64_t limit);

/// True when `s` holds a control character (bytes 0x00-0x1f and 0x7f).
bool has_control_character(std::string_view s);

/// `s` with control characters written as \n, \t, \xNN (for one-line messages).
std::string escape_control(std::string_view s);

/// "" when `path` may be used as the path of an input or output; else the reason (a control
/// character, empty). `what` names the option ("--out").
std::string path_problem(std::string_view what, std::string_view path);

/// Physical memory of this machine in bytes.
std::uint64_t physical_memory_bytes();

/// The address-space limit (ulimit -v, RLIMIT_AS) in bytes, or 0 when unlimited.
std::uint64_t address_space_limit_bytes();

}  // namespace shoal::sim
