#include "gpu/shader.hpp"

#include <algorithm>
#include <cstring>
#include <regex>
#include <sstream>

#include "gpu/gl.hpp"
#include "gpu/gpu_error.hpp"

namespace shoal::gpu {

namespace {

constexpr const char* kShaderDir = "gpu/shaders/";

// The embedded file `file` names: under gpu/shaders/, else a path from the source root (the
// shared C++/GLSL headers, e.g. "kernels/agent_math.hpp"). Sets `name` to the path found.
const char* find_source(const std::string& file, std::string& name) {
  for (const std::string& candidate : {kShaderDir + file, file})
    for (const ShaderSource& s : embedded_shaders())
      if (candidate == s.name) {
        name = candidate;
        return s.text;
      }
  return nullptr;
}

// Appends `file` to out with its includes expanded (each file once), numbering it in `files`.
void expand(const std::string& file, std::string& out, std::vector<std::string>& files, bool top,
            const std::vector<std::string>& defines) {
  std::string name;
  const char* text = find_source(file, name);
  if (text == nullptr) throw GpuError("gpu: no shader file " + std::string(kShaderDir) + file);
  const int number = static_cast<int>(files.size());
  files.push_back(name);
  std::istringstream in(text);
  std::string line;
  int line_no = 0;
  static const std::regex include_re(R"re(^\s*#\s*include\s+"([A-Za-z0-9_./-]+)"\s*$)re");
  while (std::getline(in, line)) {
    ++line_no;
    std::smatch m;
    static const std::regex directive_re(R"re(^\s*#\s*include\b.*)re");
    if (std::regex_match(line, directive_re)) {
      if (!std::regex_match(line, m, include_re))
        throw GpuError("gpu: " + files[static_cast<std::size_t>(number)] + ":" + std::to_string(line_no) +
                       ": malformed #include (want #include \"name.glsl\")");
      const std::string inc = m[1].str();
      std::string inc_name;
      if (find_source(inc, inc_name) == nullptr || std::find(files.begin(), files.end(), inc_name) == files.end()) {
        expand(inc, out, files, false, defines);
      }
      out += "#line " + std::to_string(line_no + 1) + " " + std::to_string(number) + "\n";
      continue;
    }
    if (top && line_no == 1) {
      if (line.rfind("#version", 0) != 0) throw GpuError("gpu: " + files[0] + ":1: the first line must be #version");
      out += line + "\n";
      for (const std::string& d : defines) out += "#define " + d + "\n";
      out += "#line 2 0\n";
      continue;
    }
    if (!top && line_no == 1) out += "#line 1 " + std::to_string(number) + "\n";
    out += line + "\n";
  }
}

std::string info_log(GLuint object, bool program) {
  GLint len = 0;
  if (program)
    glGetProgramiv(object, GL_INFO_LOG_LENGTH, &len);
  else
    glGetShaderiv(object, GL_INFO_LOG_LENGTH, &len);
  std::string log(static_cast<std::size_t>(std::max(len, 1)), '\0');
  if (program)
    glGetProgramInfoLog(object, len, nullptr, log.data());
  else
    glGetShaderInfoLog(object, len, nullptr, log.data());
  log.resize(std::strlen(log.c_str()));
  return log;
}

}  // namespace

std::string preprocess(const std::string& file, const std::vector<std::string>& defines,
                       std::vector<std::string>& files) {
  files.clear();
  std::string out;
  expand(file, out, files, true, defines);
  return out;
}

std::string describe_log(const std::string& log, const std::vector<std::string>& files) {
  // Mesa: "0:12(5): error: ..."; NVIDIA: "0(12) : error C1008: ...".
  static const std::regex prefix_re(R"re(^\s*(\d+)(?::(\d+)\(\d+\)|\((\d+)\))\s*:\s*(.*)$)re");
  std::istringstream in(log);
  std::string line, out;
  int shown = 0;
  while (std::getline(in, line)) {
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    std::smatch m;
    std::string item;
    if (std::regex_match(line, m, prefix_re)) {
      const auto number = static_cast<std::size_t>(std::stoul(m[1].str()));
      const std::string file = number < files.size() ? files[number] : "source " + m[1].str();
      item = file + ":" + (m[2].matched ? m[2].str() : m[3].str()) + ": " + m[4].str();
    } else {
      item = line;
    }
    // Warnings are noise in a one-line error: keep errors first, and at most three items.
    if (item.find("warning") != std::string::npos && item.find("error") == std::string::npos) continue;
    if (shown++ == 3) {
      out += "; ...";
      break;
    }
    out += (out.empty() ? "" : "; ") + item;
  }
  return out.empty() ? "(empty info log)" : out;
}

ComputeProgram ComputeProgram::build(const std::string& name, const std::string& text,
                                     const std::vector<std::string>& files) {
  const GLuint sh = glCreateShader(GL_COMPUTE_SHADER);
  const char* src = text.c_str();
  glShaderSource(sh, 1, &src, nullptr);
  glCompileShader(sh);
  GLint ok = 0;
  glGetShaderiv(sh, GL_COMPILE_STATUS, &ok);
  if (ok != GL_TRUE) {
    const std::string log = info_log(sh, false);
    glDeleteShader(sh);
    throw GpuError("gpu: compiling " + name + " failed: " + describe_log(log, files));
  }
  const GLuint prog = glCreateProgram();
  glAttachShader(prog, sh);
  glLinkProgram(prog);
  glDeleteShader(sh);
  glGetProgramiv(prog, GL_LINK_STATUS, &ok);
  if (ok != GL_TRUE) {
    const std::string log = info_log(prog, true);
    glDeleteProgram(prog);
    throw GpuError("gpu: linking " + name + " failed: " + describe_log(log, files));
  }
  return ComputeProgram(prog, name);
}

ComputeProgram::ComputeProgram(const std::string& file, const std::vector<std::string>& defines) {
  std::vector<std::string> files;
  const std::string text = preprocess(file, defines, files);
  *this = build(kShaderDir + file, text, files);
}

ComputeProgram ComputeProgram::from_text(const std::string& name, const std::string& text) {
  return build(name, text, {name});
}

ComputeProgram::~ComputeProgram() {
  if (id_ != 0) glDeleteProgram(id_);
}

ComputeProgram& ComputeProgram::operator=(ComputeProgram&& o) noexcept {
  if (this != &o) {
    if (id_ != 0) glDeleteProgram(id_);
    id_ = std::exchange(o.id_, 0);
    name_ = std::move(o.name_);
  }
  return *this;
}

int ComputeProgram::uniform(const char* name) const {
  const GLint loc = glGetUniformLocation(id_, name);
  if (loc < 0) throw GpuError("gpu: " + name_ + " has no active uniform '" + name + "'");
  return loc;
}

// Setters follow GL: a uniform the driver optimised away (location -1) is ignored.
void ComputeProgram::set(const char* name, double v) const {
  glProgramUniform1d(id_, glGetUniformLocation(id_, name), v);
}
void ComputeProgram::set(const char* name, std::int32_t v) const {
  glProgramUniform1i(id_, glGetUniformLocation(id_, name), v);
}
void ComputeProgram::set(const char* name, std::uint32_t v) const {
  glProgramUniform1ui(id_, glGetUniformLocation(id_, name), v);
}
void ComputeProgram::set(const char* name, double a, double b, double c) const {
  glProgramUniform3d(id_, glGetUniformLocation(id_, name), a, b, c);
}
void ComputeProgram::set_u64(const char* name, std::uint64_t v) const {
  // uvec2(lo, hi), the order unpackUint2x32-style helpers in common.glsl use.
  glProgramUniform2ui(id_, glGetUniformLocation(id_, name), static_cast<GLuint>(v & 0xffffffffu),
                      static_cast<GLuint>(v >> 32));
}

void ComputeProgram::dispatch(std::size_t items, unsigned local_size) const {
  if (items == 0) return;
  GLint max_x = 0;
  glGetIntegeri_v(GL_MAX_COMPUTE_WORK_GROUP_COUNT, 0, &max_x);
  const std::size_t groups = (items + local_size - 1) / local_size;
  const auto gx = static_cast<GLuint>(std::min<std::size_t>(groups, static_cast<std::size_t>(max_x)));
  const auto gy = static_cast<GLuint>((groups + gx - 1) / gx);
  glUseProgram(id_);
  glDispatchCompute(gx, gy, 1);
  glUseProgram(0);
  // The next kernel or readback sees this one's writes.
  glMemoryBarrier(GL_SHADER_STORAGE_BARRIER_BIT | GL_BUFFER_UPDATE_BARRIER_BIT);
  const GLenum e = glGetError();
  if (e != GL_NO_ERROR)
    throw GpuError("gpu: glDispatchCompute of " + name_ + " failed (GL error " + std::to_string(e) + ")");
}

}  // namespace shoal::gpu
