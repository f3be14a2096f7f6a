// The GPU's shader sources as text, no GL context needed: the include expansion keeps each file's
// line numbers; the C++ headers the shaders include (kernels/*_agent.hpp, agent_math.hpp, ...) are
// embedded as they are, with only gpu/embed_shaders.cmake's two rewrites; and each piece of logic
// has one copy: no shader, and no other kernel source, defines a function, a struct or a constant
// of those shared headers or spells out one of their long literals (a polynomial coefficient).
// The checks read the embedded table (gpu::embedded_shaders()), the text the driver compiles.
#include <gtest/gtest.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "gpu/gpu_error.hpp"
#include "gpu/shader.hpp"

using namespace shoal;

namespace {

// The source tree: compiled in, or from SHOAL_SOURCE_DIR when set.
std::string source_dir() {
  const char* e = std::getenv("SHOAL_SOURCE_DIR");
  return e != nullptr ? e : SHOAL_SOURCE_DIR;
}

std::string read_source(const std::string& rel) {
  std::ifstream in(source_dir() + "/" + rel);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

bool ends_with(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

// A decimal number in a source text: its value, its spelling and its line.
struct Literal {
  double value;
  std::string text;
  int line;
};

// The decimal numbers of text (each where no identifier character, digit or '.' precedes it, so
// vec3 or x2 give none), with their significant digits counted in the mantissa (no leading or
// trailing zeros): 8.33333333332248946124e-03 has 21, 0.5 has 1.
std::vector<Literal> literals(const std::string& text, int min_digits) {
  std::vector<Literal> out;
  int line = 1;
  for (std::size_t i = 0; i < text.size(); ++i) {
    const char ch = text[i];
    if (ch == '\n') ++line;
    const bool starts =
        std::isdigit(static_cast<unsigned char>(ch)) != 0 ||
        (ch == '.' && i + 1 < text.size() && std::isdigit(static_cast<unsigned char>(text[i + 1])) != 0);
    if (!starts) continue;
    if (i > 0) {
      const char prev = text[i - 1];
      if (std::isalnum(static_cast<unsigned char>(prev)) != 0 || prev == '_' || prev == '.') continue;
    }
    char* end = nullptr;
    const double v = std::strtod(text.c_str() + i, &end);
    const std::size_t n = static_cast<std::size_t>(end - (text.c_str() + i));
    if (n == 0) continue;
    const std::string spelled = text.substr(i, n);
    if (spelled.size() > 1 && spelled[0] == '0' && (spelled[1] == 'x' || spelled[1] == 'X')) {
      i += n - 1;  // a hexadecimal number: a bit mask or a power of two by its bits, not a formula
      continue;
    }
    std::string mantissa = spelled.substr(0, spelled.find_first_of("eE"));
    mantissa.erase(std::remove(mantissa.begin(), mantissa.end(), '.'), mantissa.end());
    const std::size_t first = mantissa.find_first_not_of('0'), last = mantissa.find_last_not_of('0');
    const int digits = first == std::string::npos ? 0 : static_cast<int>(last - first + 1);
    // The suffix as written (LF after the embedder, lf by hand) belongs to the spelling.
    std::size_t j = i + n;
    while (j < text.size() && std::isalpha(static_cast<unsigned char>(text[j])) != 0) ++j;
    if (digits >= min_digits) out.push_back({std::fabs(v), text.substr(i, j - i), line});
    i = j - 1;
  }
  return out;
}

// text with its comments blanked (newlines kept, so lines stay), for the definitions' search.
std::string without_comments(const std::string& text) {
  std::string out = text;
  for (std::size_t i = 0; i + 1 < out.size(); ++i) {
    if (out[i] == '/' && out[i + 1] == '/') {
      for (; i < out.size() && out[i] != '\n'; ++i) out[i] = ' ';
    } else if (out[i] == '/' && out[i + 1] == '*') {
      const std::size_t end = std::min(out.find("*/", i + 2), out.size() - 2) + 2;
      for (; i < end; ++i)
        if (out[i] != '\n') out[i] = ' ';
      --i;
    }
  }
  return out;
}

int line_of(const std::string& text, std::size_t pos) {
  return 1 + static_cast<int>(std::count(text.begin(), text.begin() + static_cast<long>(pos), '\n'));
}

// A literal of this many significant digits or more is a constant worth one name: the fdlibm
// coefficients have 21, the powers of two of hypot 20, the rounding shift 16.
constexpr int kLongDigits = 6;

// The shared headers as embedded (name -> text) and the shaders (.comp, .glsl) as embedded.
std::map<std::string, std::string> embedded(bool headers) {
  std::map<std::string, std::string> out;
  for (const gpu::ShaderSource& s : gpu::embedded_shaders()) {
    const std::string name = s.name;
    if (ends_with(name, ".hpp") == headers) out[name] = s.text;
  }
  return out;
}

}  // namespace

TEST(GpuShader, IncludesKeepTheLineNumbersOfTheirOwnFile) {
  std::vector<std::string> files;
  const std::string text = gpu::preprocess("zoh_substeps.comp", {"LOCAL_SIZE 64"}, files);
  ASSERT_EQ(files.size(), 5u);
  EXPECT_EQ(files[0], "gpu/shaders/zoh_substeps.comp");
  EXPECT_EQ(files[1], "gpu/shaders/common.glsl");
  EXPECT_EQ(files[2], "kernels/agent_math.hpp");
  EXPECT_EQ(files[3], "kernels/soft_fp64.hpp");
  EXPECT_EQ(files[4], "kernels/zoh_agent.hpp");
  EXPECT_NE(text.find("#define LOCAL_SIZE 64\n#line 2 0\n"), std::string::npos);
  EXPECT_NE(text.find("#line 1 1\n"), std::string::npos);
  // The driver's "1:20(3): error" becomes common.glsl:20, NVIDIA's "0(7) : error" the .comp's line 7.
  EXPECT_EQ(gpu::describe_log("1:20(3): error: x", files), "gpu/shaders/common.glsl:20: error: x");
  EXPECT_EQ(gpu::describe_log("0(7) : error C1008: y", files), "gpu/shaders/zoh_substeps.comp:7: error C1008: y");
  EXPECT_THROW(gpu::preprocess("no_such.comp", {}, files), gpu::GpuError);
}

TEST(GpuShader, TheShadersIncludeTheCppHeaderOfThePerAgentMath) {
  // One source: each embedded C++ header is the file itself, line for line, with only SHOAL_D(x)
  // written as xLF and its C++ #include <...> lines blanked (gpu/embed_shaders.cmake).
  const std::map<std::string, std::string> headers = embedded(true);
  for (const char* name : {"kernels/agent_math.hpp", "kernels/zoh_agent.hpp", "kernels/navigation_agent.hpp"})
    EXPECT_EQ(headers.count(name), 1u) << name << " is not embedded";
  for (const auto& [name, text] : headers) {
    const std::string file = read_source(name);
    ASSERT_FALSE(file.empty()) << source_dir() << "/" << name;
    std::string expect = std::regex_replace(file, std::regex(R"(SHOAL_D\(([^()]*)\))"), "$1LF");
    expect = std::regex_replace(expect, std::regex("#include <[^>\n]*>"), "// (a C++ header)");
    EXPECT_EQ(text, expect) << name;
    EXPECT_FALSE(std::regex_search(text, std::regex(R"(SHOAL_D\([-0-9.])"))) << name << ": a literal without LF";
  }
  // The substep kernel runs the header's substeps and takes its sines through sincos_reduced.
  std::vector<std::string> files;
  const std::string text = gpu::preprocess("zoh_substeps.comp", {"LOCAL_SIZE 64"}, files);
  EXPECT_NE(text.find("SHOAL_FN void sincos_reduced("), std::string::npos);
  EXPECT_NE(text.find("sincos_reduced(x, ps, pc);"), std::string::npos);
  EXPECT_NE(text.find("SHOAL_FN int zoh_agent_substeps("), std::string::npos);
  EXPECT_NE(text.find("= zoh_agent_substeps(d, substeps, a, nonfinite);"), std::string::npos);
  // The polynomial is in the expanded text once, from agent_math.hpp (with the embedder's LF; a
  // copy by hand would have lf or LF, hence the search without case).
  std::string lower = text;
  std::transform(lower.begin(), lower.end(), lower.begin(), [](unsigned char ch) { return std::tolower(ch); });
  const std::string coefficient = "1.58969099521155010221e-10lf";
  EXPECT_NE(lower.find(coefficient), std::string::npos);
  EXPECT_EQ(lower.find(coefficient), lower.rfind(coefficient)) << "two copies";
  EXPECT_NE(text.find("1.58969099521155010221e-10LF"), std::string::npos) << "the header's, as embedded";
}

TEST(GpuShader, NoShaderOrKernelHasACopyOfASharedFunctionOrConstant) {
  const std::map<std::string, std::string> headers = embedded(true);
  const std::map<std::string, std::string> shaders = embedded(false);
  ASSERT_FALSE(headers.empty());
  ASSERT_GT(shaders.size(), 10u);
  // What the shared headers define: functions (SHOAL_FN), structs and named constants, and where.
  std::map<std::string, std::string> defined;  // name -> header:line
  const std::regex fn_re(R"(SHOAL_FN\s+\w+\s+(\w+)\s*\()"), struct_re(R"(\bstruct\s+(\w+)\s*\{)");
  const std::regex const_re(R"(\bconst\s+(?:double|int|uint|bool)\s+(k\w+)\s*=)");
  for (const auto& [name, text] : headers)
    for (const std::regex* re : {&fn_re, &struct_re, &const_re})
      for (auto it = std::sregex_iterator(text.begin(), text.end(), *re); it != std::sregex_iterator(); ++it)
        defined[(*it)[1].str()] = name + ":" + std::to_string(line_of(text, static_cast<std::size_t>(it->position(1))));
  for (const char* name : {"sincos_reduced", "arc_factors_small", "zoh_agent_substeps", "clamp_to", "kSinS6"})
    ASSERT_EQ(defined.count(name), 1u) << name;
  // Each long literal of the headers, by value (the sign aside): its one definition.
  std::map<double, std::string> constants;  // |value| -> header:line spelling
  std::vector<std::string> problems;
  for (const auto& [name, text] : headers)
    for (const Literal& l : literals(text, kLongDigits)) {
      const std::string where = name + ":" + std::to_string(l.line) + " (" + l.text + ")";
      const auto [it, fresh] = constants.emplace(l.value, where);
      if (!fresh) problems.push_back(where + " repeats " + it->second + ": give the constant one name");
    }
  ASSERT_GT(constants.size(), 40u);
  // The sources that must use those names: every shader, and the C++ of every layer that runs the
  // model besides the headers (the lane kernels broadcast the named constants).
  std::map<std::string, std::string> users = shaders;
  for (const char* layer : {"kernels", "sim", "mpi", "gpu"})
    for (const auto& entry : std::filesystem::directory_iterator(source_dir() + "/" + layer)) {
      const std::string rel = std::string(layer) + "/" + entry.path().filename().string();
      if ((ends_with(rel, ".cpp") || ends_with(rel, ".hpp")) && headers.count(rel) == 0) users[rel] = read_source(rel);
    }
  ASSERT_GT(users.size(), shaders.size());
  for (const auto& [name, text] : users) {
    for (const Literal& l : literals(text, 1)) {
      const auto it = constants.find(l.value);
      if (it != constants.end())
        problems.push_back(name + ":" + std::to_string(l.line) + ": " + l.text + " is the constant of " + it->second +
                           ": use its name");
    }
    if (!ends_with(name, ".comp") && !ends_with(name, ".glsl")) continue;
    const std::string code = without_comments(text);
    // A definition in a shader: a type (or struct) before the name, then '(' for a function, '='
    // or ';' for a variable, '{' for a struct. A call or a use has no type word before it.
    for (const auto& [fn, where] : defined) {
      const std::regex def_re("(?:^|[\\s;{}(,])(?:(?:precise|const|in|out|inout)\\s+)*(\\w+)\\s+" + fn +
                              "\\s*(\\(|=|;|\\{|\\[)");
      for (auto it = std::sregex_iterator(code.begin(), code.end(), def_re); it != std::sregex_iterator(); ++it) {
        const std::string type = (*it)[1].str();
        if (type == "return" || type == "else" || type == "case") continue;
        problems.push_back(name + ":" + std::to_string(line_of(code, static_cast<std::size_t>(it->position(1)))) +
                           ": defines " + fn + ", which " + where + " defines: include the header instead");
      }
    }
  }
  std::string all;
  for (const std::string& p : problems) all += "\n  " + p;
  EXPECT_TRUE(problems.empty()) << problems.size() << " copies:" << all;
}

// GLSL's `precise` reaches only the values computed in the function that declares it (GLSL 4.60
// section 4.7.1): a shared header whose double local is not SHOAL_PRECISE, or whose double function
// returns an expression computed in the return itself, leaves a driver free to fuse or reassociate
// it. Every double local of every shared header's SHOAL_FN body is SHOAL_PRECISE, and a double
// function returns a precise local, a literal, a call or a selection of those.
TEST(GpuShader, EveryDoubleOfASharedHeaderIsPrecise) {
  const std::map<std::string, std::string> headers = embedded(true);
  ASSERT_FALSE(headers.empty());
  const std::regex local_re(R"(^\s+(SHOAL_PRECISE\s+)?(const\s+)?double\s+[A-Za-z_]\w*\s*(=|,|;|\[))");
  const std::regex return_re(R"(\breturn\s+([^;]*);)");
  const std::regex arith_re(R"([\w)]\s*[-+*/]\s*[\w(.])");  // a binary operator between two operands
  std::vector<std::string> problems;
  int locals = 0, returns = 0;
  for (const auto& [name, text] : headers) {
    std::istringstream in(without_comments(text));
    std::string line;
    int n = 0, depth = 0;
    bool in_fn = false, double_fn = false;
    while (std::getline(in, line)) {
      ++n;
      if (line.rfind("SHOAL_FN", 0) == 0) in_fn = true, depth = 0, double_fn = line.rfind("SHOAL_FN double", 0) == 0;
      if (!in_fn) continue;
      std::smatch m;
      if (depth > 0 && std::regex_search(line, m, local_re)) {
        ++locals;
        if (!m[1].matched)
          problems.push_back(name + ":" + std::to_string(n) + ": a double local without SHOAL_PRECISE");
      }
      if (double_fn && std::regex_search(line, m, return_re)) {
        ++returns;
        std::string e = m[1].str();
        e = std::regex_replace(e, std::regex(R"(SHOAL_D\([^()]*\))"), "1");  // a literal is no operation
        if (std::regex_search(e, arith_re))
          problems.push_back(name + ":" + std::to_string(n) + ": returns arithmetic (" + m[1].str() +
                             "): return a SHOAL_PRECISE local");
      }
      depth += static_cast<int>(std::count(line.begin(), line.end(), '{')) -
               static_cast<int>(std::count(line.begin(), line.end(), '}'));
      if (depth <= 0 && line.find('}') != std::string::npos) in_fn = false;
    }
  }
  EXPECT_GT(locals, 100);
  EXPECT_GT(returns, 20);
  EXPECT_TRUE(problems.empty()) << problems.size() << " imprecise values:\n  " << [&] {
    std::string s;
    for (const std::string& p : problems) s += p + "\n  ";
    return s;
  }();
}
