#pragma once
// Compute-shader programs from the embedded gpu/shaders/ files: `#include "name.glsl"` pulls in
// shared code (once per program), `#line` directives keep every line number that of its own
// file, and a compile failure names the file and line.
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace shoal::gpu {

/// One shader file: its path from the repository root (e.g. "gpu/shaders/common.glsl") and text.
struct ShaderSource {
  const char* name;
  const char* text;
};

/// Every file of gpu/shaders/, embedded at build time (gpu/embed_shaders.cmake).
const std::vector<ShaderSource>& embedded_shaders();

/// The text of `file` (a name under gpu/shaders/, e.g. "zoh_substeps.comp") with its #includes
/// expanded and `defines` ("NAME VALUE") inserted after #version; `files` receives the names of
/// the source-string numbers the #line directives use (0 = `file`). Throws GpuError for a missing
/// file or a malformed #include, naming the file and line.
std::string preprocess(const std::string& file, const std::vector<std::string>& defines,
                       std::vector<std::string>& files);

/// A linked compute program; owns the GL program object. Movable, not copyable.
class ComputeProgram {
 public:
  /// Compiles and links gpu/shaders/`file` with `defines`; throws GpuError with the file and
  /// line of the first error from the driver's log. Needs a current GlContext.
  explicit ComputeProgram(const std::string& file, const std::vector<std::string>& defines = {});
  /// Compiles `text` (already preprocessed), naming it `name` in errors; for tests.
  static ComputeProgram from_text(const std::string& name, const std::string& text);
  ~ComputeProgram();
  ComputeProgram(ComputeProgram&& o) noexcept : id_(std::exchange(o.id_, 0)), name_(std::move(o.name_)) {}
  ComputeProgram& operator=(ComputeProgram&& o) noexcept;
  ComputeProgram(const ComputeProgram&) = delete;
  ComputeProgram& operator=(const ComputeProgram&) = delete;

  /// The GL program object.
  unsigned id() const { return id_; }
  /// Location of uniform `name`; throws GpuError when the program has no such active uniform.
  int uniform(const char* name) const;
  /// Sets a uniform of the program (no glUseProgram needed); one the driver removed is ignored.
  void set(const char* name, double v) const;
  void set(const char* name, std::int32_t v) const;
  void set(const char* name, std::uint32_t v) const;
  void set(const char* name, double a, double b, double c) const;
  /// Sets a uvec2 uniform (e.g. the two halves of a 64-bit key).
  void set_u64(const char* name, std::uint64_t v) const;
  /// Runs the program over `items` invocations in groups of `local_size` (1D; the y dimension
  /// takes the overflow past GL_MAX_COMPUTE_WORK_GROUP_COUNT[0]; the shader derives the item
  /// index with item_index() from common.glsl).
  void dispatch(std::size_t items, unsigned local_size) const;

 private:
  ComputeProgram(unsigned id, std::string name) : id_(id), name_(std::move(name)) {}
  static ComputeProgram build(const std::string& name, const std::string& text, const std::vector<std::string>& files);
  unsigned id_ = 0;
  std::string name_;
};

/// Maps a driver's info log onto file names: "file:line: message" per error, joined into one line.
/// Understands Mesa's "S:L(C): " and NVIDIA's "S(L) : " prefixes (S = source-string number).
std::string describe_log(const std::string& log, const std::vector<std::string>& files);

}  // namespace shoal::gpu
