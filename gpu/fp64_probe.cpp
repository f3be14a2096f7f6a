#include "gpu/fp64_probe.hpp"

#include <unistd.h>

#include <algorithm>
#include <bit>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <random>
#include <span>
#include <sstream>
#include <vector>

#include "gpu/buffer.hpp"
#include "gpu/gl_context.hpp"
#include "gpu/gpu_error.hpp"
#include "gpu/shader.hpp"
#include "kernels/agent_math.hpp"
#include "kernels/soft_fp64.hpp"

namespace fs = std::filesystem;

namespace shoal::gpu {

namespace {

// The probe's operations, as fp64_probe.comp numbers them.
enum Op : std::uint32_t {
  kDiv = 0,
  kSqrt = 1,
  kMulAdd = 2,
  kFma = 3,
  kRoundedMultiple = 4,
  kAddSub = 5,
  kMul = 6,
  kAdd = 7,
  kSoftDiv = 8,
  kSoftSqrt = 9
};

// Bumped whenever the cases change, so an old cache entry is not trusted for a new probe.
constexpr int kProbeVersion = 1;
const double kShift = kernels::kRoundShift;  // 1.5 * 2^52, agent_math.hpp's
constexpr unsigned kLocal = 64;

struct Case {
  Op op;
  double a, b, c;
};

std::uint64_t bits(double x) { return std::bit_cast<std::uint64_t>(x); }
double from_bits(std::uint64_t b) { return std::bit_cast<double>(b); }
double mantissa_times(std::mt19937_64& rng, int e) {
  return std::ldexp(1.0 + static_cast<double>(rng() >> 12) * 0x1p-52, e);
}

// The host's IEEE result of a case (built with -ffp-contract=off: a * b + c rounds twice).
double host(const Case& k) {
  switch (k.op) {
    case kDiv:
      return k.a / k.b;
    case kSqrt:
      return std::sqrt(k.a);
    case kMulAdd:
      return k.a * k.b + k.c;
    case kFma:
      return std::fma(k.a, k.b, k.c);
    case kRoundedMultiple:
      return (k.a * k.b + kShift) - kShift;
    case kAddSub:
      return (k.a + k.b) - k.b;
    case kMul:
      return k.a * k.b;
    case kAdd:
      return k.a + k.b;
    case kSoftDiv:
      return kernels::soft_div(k.a, k.b);
    case kSoftSqrt:
      return kernels::soft_sqrt(k.a);
  }
  return 0;
}

// The division and sqrt operands: exhaustive small integers, cases next to a rounding midpoint
// built on the host, random mantissas over wide exponents, random bit patterns, quotients in the
// subnormal range and past overflow, and every pair of special values.
void division_cases(std::vector<Case>& out, Op op) {
  std::mt19937_64 rng(20261225);
  for (int a = 1; a <= 64; ++a)
    for (int b = 1; b <= 64; ++b) out.push_back({op, static_cast<double>(a), static_cast<double>(b), 0});
  std::uniform_int_distribution<int> mid(-300, 300), wide(-1074, 1023), sub(-1080, -1020);
  for (int i = 0; i < 4096; ++i) {
    const double q = mantissa_times(rng, mid(rng)), b = mantissa_times(rng, mid(rng));
    const double half = (std::nextafter(q, 2 * q) - q) * 0.5;
    out.push_back({op, std::fma(q, b, half * b), b, 0});
  }
  for (int i = 0; i < 4096; ++i)
    out.push_back({op, mantissa_times(rng, wide(rng)), -mantissa_times(rng, wide(rng)), 0});
  for (int i = 0; i < 4096; ++i) out.push_back({op, from_bits(rng()), from_bits(rng()), 0});
  for (int i = 0; i < 1024; ++i) {
    const double a = mantissa_times(rng, wide(rng));
    int ea = 0;
    std::frexp(a, &ea);
    out.push_back({op, a, mantissa_times(rng, std::clamp(ea - sub(rng), -1074, 1023)), 0});
  }
  const double inf = std::numeric_limits<double>::infinity(), nan = std::numeric_limits<double>::quiet_NaN();
  const double den = std::numeric_limits<double>::denorm_min(), tiny = std::numeric_limits<double>::min();
  const double big = std::numeric_limits<double>::max();
  const double specials[] = {0.0, -0.0, inf, -inf, nan, den, -den, 3 * den, tiny, -tiny, big, -big, 1.0, -3.0, 0.1};
  for (double a : specials)
    for (double b : specials) out.push_back({op, a, b, 0});
}

void sqrt_cases(std::vector<Case>& out, Op op) {
  std::mt19937_64 rng(1225);
  std::uniform_int_distribution<int> mid(-500, 500), wide(-1074, 1023);
  for (int i = 0; i < 4096; ++i) {
    const double r = mantissa_times(rng, mid(rng));
    const double x = std::fma(r, r, r * (std::nextafter(r, 2 * r) - r));  // next to (r + ulp/2)^2
    out.push_back({op, x, 0, 0});
    out.push_back({op, std::nextafter(x, 0.0), 0, 0});
  }
  for (int i = 0; i < 4096; ++i) out.push_back({op, mantissa_times(rng, wide(rng)), 0, 0});
  for (std::uint64_t k = 1; k <= 1024; ++k) {
    const double x = static_cast<double>(k * k);
    out.push_back({op, x, 0, 0});
    out.push_back({op, std::nextafter(x, 0.0), 0, 0});
    out.push_back({op, std::nextafter(x, 2 * x), 0, 0});
  }
  const double inf = std::numeric_limits<double>::infinity(), nan = std::numeric_limits<double>::quiet_NaN();
  for (double x : {0.0, -0.0, inf, -inf, nan, -1.0, std::numeric_limits<double>::denorm_min(),
                   std::numeric_limits<double>::min(), std::numeric_limits<double>::max(), 2.0})
    out.push_back({op, x, 0, 0});
}

// Contraction, reassociation, subnormals and fma: the products a * b + c with c = -fl(a b), where
// a fused result is the product's rounding error and an unfused one is zero; the rounding of
// sincos_reduced at arguments where fusing it changes the integer; (a + b) - b with a lost in b;
// subnormal products, sums and operands.
void arithmetic_cases(std::vector<Case>& out) {
  std::mt19937_64 rng(4);
  for (int i = 0; i < 256; ++i) {
    const double a = mantissa_times(rng, 0), b = mantissa_times(rng, 0);
    out.push_back({kMulAdd, a, b, -(a * b)});
    out.push_back({kFma, a, b, -(a * b)});
  }
  const double two_over_pi = kernels::kInvPio2;
  std::uniform_real_distribution<double> arg(-1e5, 1e5);
  int discriminating = 0;
  for (int i = 0; i < 200000 && discriminating < 128; ++i) {
    const double r = arg(rng);
    if ((r * two_over_pi + kShift) - kShift == std::fma(r, two_over_pi, kShift) - kShift) continue;
    out.push_back({kRoundedMultiple, r, two_over_pi, 0});
    ++discriminating;
  }
  for (int i = 0; i < 128; ++i) out.push_back({kRoundedMultiple, arg(rng), two_over_pi, 0});
  for (int i = 0; i < 128; ++i) {
    out.push_back({kAddSub, mantissa_times(rng, -60), 1.0, 0});  // a lost: 0, not a
    out.push_back({kAddSub, mantissa_times(rng, -2), kShift, 0});
  }
  const double den = std::numeric_limits<double>::denorm_min();
  for (int i = 0; i < 128; ++i) {
    out.push_back({kMul, mantissa_times(rng, -540), mantissa_times(rng, -540), 0});  // a subnormal product
    out.push_back({kMul, static_cast<double>(rng() % 1000 + 1) * den, 1.0, 0});      // a subnormal operand
    out.push_back({kAdd, static_cast<double>(rng() % 1000 + 1) * den, static_cast<double>(rng() % 1000) * den, 0});
    out.push_back({kAdd, mantissa_times(rng, -1022), -mantissa_times(rng, -1022), 0});  // subnormal differences
  }
}

std::string hex(double x) {
  char buf[48];
  std::snprintf(buf, sizeof buf, "%a", x);
  return buf;
}

std::string describe_case(const Case& k, double device) {
  static const char* names[] = {"div",     "sqrt", "a*b+c", "fma",      "rounded multiple",
                                "(a+b)-b", "mul",  "add",   "soft div", "soft sqrt"};
  std::string s = std::string(names[k.op]) + " a=" + hex(k.a);
  if (k.op != kSqrt && k.op != kSoftSqrt) s += " b=" + hex(k.b);
  if (k.op == kMulAdd || k.op == kFma) s += " c=" + hex(k.c);
  return s + ": device " + hex(device) + ", IEEE " + hex(host(k));
}

std::string cache_dir() {
  if (const char* env = std::getenv(kFp64CacheEnv); env != nullptr && *env != '\0') return env;
  if (const char* xdg = std::getenv("XDG_CACHE_HOME"); xdg != nullptr && *xdg == '/')
    return (fs::path(xdg) / "shoal").string();
  if (const char* home = std::getenv("HOME"); home != nullptr && *home == '/')
    return (fs::path(home) / ".cache" / "shoal").string();
  return "";
}

std::string context_key(const GlContext& ctx) {
  return ctx.renderer() + " | " + ctx.version() + " | probe " + std::to_string(kProbeVersion);
}

// The cache file: one JSON object mapping keys to verdicts. Anything unreadable counts as empty.
nlohmann::json read_cache(const fs::path& file) {
  std::ifstream in(file);
  if (!in) return nlohmann::json::object();
  try {
    nlohmann::json j = nlohmann::json::parse(in);
    return j.is_object() ? j : nlohmann::json::object();
  } catch (const nlohmann::json::exception&) {
    return nlohmann::json::object();
  }
}

// Writes the cache through a temporary name in the same folder and a rename, so a reader sees
// the old file or the new one, never half of one. A failure leaves the cache as it was.
void write_cache(const fs::path& file, const nlohmann::json& j) {
  std::error_code ec;
  fs::create_directories(file.parent_path(), ec);
  const fs::path tmp = file.string() + "." + std::to_string(::getpid()) + ".tmp";
  {
    std::ofstream out(tmp, std::ios::trunc);
    if (!out) return;
    out << j.dump(2) << "\n";
    if (!out.flush()) {
      fs::remove(tmp, ec);
      return;
    }
  }
  fs::rename(tmp, file, ec);
  if (ec) fs::remove(tmp, ec);
}

}  // namespace

Fp64Verdict run_fp64_probe(GlContext& ctx) {
  const auto start = std::chrono::steady_clock::now();
  ctx.make_current();
  std::vector<Case> cases;
  division_cases(cases, kDiv);
  sqrt_cases(cases, kSqrt);
  arithmetic_cases(cases);
  const std::size_t hardware = cases.size();
  for (std::size_t i = 0; i < hardware; ++i)  // the software routines on the same operands
    if (cases[i].op == kDiv || cases[i].op == kSqrt)
      cases.push_back({cases[i].op == kDiv ? kSoftDiv : kSoftSqrt, cases[i].a, cases[i].b, 0});
  const std::size_t n = cases.size(), stride = column_stride(n);
  std::vector<std::uint32_t> ops(n);
  std::vector<double> a(n), b(n), c(n), result(n);
  for (std::size_t i = 0; i < n; ++i) ops[i] = cases[i].op, a[i] = cases[i].a, b[i] = cases[i].b, c[i] = cases[i].c;
  ComputeProgram program("fp64_probe.comp", {"LOCAL_SIZE " + std::to_string(kLocal)});
  ColumnBuffer op_buf(1, stride, 4), arg_buf(3, stride, 8), result_buf(1, stride, 8);
  op_buf.upload(0, std::span<const std::uint32_t>(ops));
  arg_buf.upload(0, std::span<const double>(a)), arg_buf.upload(1, std::span<const double>(b));
  arg_buf.upload(2, std::span<const double>(c));
  program.set("n", static_cast<std::uint32_t>(n));
  program.set("stride", static_cast<std::uint32_t>(stride));
  op_buf.bind(0), arg_buf.bind(1), result_buf.bind(2);
  program.dispatch(n, kLocal);
  result_buf.download(0, std::span<double>(result));

  Fp64Verdict v;
  v.key = context_key(ctx);
  bool fma_fused = true, fma_unfused = true;
  std::int64_t soft_failures = 0;
  const auto fail = [&](const Case& k, double got) {
    if (v.first_failure.empty()) v.first_failure = describe_case(k, got);
  };
  for (std::size_t i = 0; i < n; ++i) {
    const Case& k = cases[i];
    const double want = host(k), got = result[i];
    // A NaN result matches any NaN from the hardware (GLSL says nothing of NaN payloads); the
    // software routines follow x86's NaN rules, so theirs must match every bit.
    const bool soft = k.op == kSoftDiv || k.op == kSoftSqrt;
    const bool same = bits(want) == bits(got) || (!soft && std::isnan(want) && std::isnan(got));
    switch (k.op) {
      case kDiv:
        ++v.div_cases;
        if (!same) ++v.div_failures, fail(k, got);
        break;
      case kSqrt:
        ++v.sqrt_cases;
        if (!same) ++v.sqrt_failures, fail(k, got);
        break;
      case kFma:
        ++v.other_cases;
        fma_fused = fma_fused && same;
        fma_unfused = fma_unfused && bits(got) == bits(k.a * k.b + k.c);
        break;
      case kMulAdd:
      case kRoundedMultiple:
        ++v.other_cases;
        if (!same) {
          ++v.other_failures, fail(k, got);
          const double fused = k.op == kMulAdd ? std::fma(k.a, k.b, k.c) : std::fma(k.a, k.b, kShift) - kShift;
          (bits(got) == bits(fused) ? v.contraction : v.reassociation) = true;
        }
        break;
      case kAddSub:
        ++v.other_cases;
        if (!same) ++v.other_failures, v.reassociation = true, fail(k, got);
        break;
      case kMul:
      case kAdd:
        ++v.other_cases;
        if (!same) ++v.other_failures, v.flushes_subnormals = true, fail(k, got);
        break;
      case kSoftDiv:
      case kSoftSqrt:
        ++v.other_cases;
        if (!same) ++soft_failures, ++v.other_failures, fail(k, got);
        break;
    }
  }
  v.div_ok = v.div_failures == 0;
  v.sqrt_ok = v.sqrt_failures == 0;
  v.fma_fused = fma_fused && !fma_unfused;
  v.soft_ok = soft_failures == 0;
  v.probe_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  return v;
}

Fp64Verdict fp64_verdict(GlContext& ctx) {
  static std::mutex mutex;
  static std::map<std::string, Fp64Verdict> memo;
  std::lock_guard lock(mutex);
  const std::string key = context_key(ctx);
  if (const auto it = memo.find(key); it != memo.end()) return it->second;
  const std::string dir = cache_dir();
  const bool use_cache = !dir.empty() && dir != "off";
  const fs::path file = fs::path(dir) / "fp64_probe.json";
  nlohmann::json cache = use_cache ? read_cache(file) : nlohmann::json::object();
  if (use_cache && cache.contains(key)) {
    if (auto v = verdict_from_json(cache[key].dump()); v && v->key == key) {
      v->cached = true;
      memo[key] = *v;
      return *v;
    }
  }
  Fp64Verdict v = run_fp64_probe(ctx);
  if (use_cache) {
    cache[key] = nlohmann::json::parse(verdict_json(v));
    write_cache(file, cache);
  }
  memo[key] = v;
  return v;
}

std::optional<std::string> fp64_refusal(const Fp64Verdict& v, const std::string& renderer) {
  std::string what;
  const auto add = [&](bool bad, const char* name) {
    if (bad) what += (what.empty() ? "" : ", ") + std::string(name);
  };
  add(v.contraction, "contracts precise a*b+c into fma");
  add(v.reassociation, "reassociates precise sums");
  add(v.flushes_subnormals, "flushes subnormals");
  if (what.empty() && v.soft_ok) return std::nullopt;
  if (what.empty()) what = "computes kernels/soft_fp64.hpp differently from the host";
  return "gpu: " + renderer + " " + what + " in double precision, so the GPU kernels cannot be bitwise the CPU's (" +
         v.first_failure + ")";
}

bool needs_soft_division(const Fp64Verdict& v) {
  return (!v.div_ok || !v.sqrt_ok) && !v.contraction && !v.reassociation && !v.flushes_subnormals && v.soft_ok;
}

std::string verdict_json(const Fp64Verdict& v) {
  const nlohmann::json j = {{"key", v.key},
                            {"div_ok", v.div_ok},
                            {"sqrt_ok", v.sqrt_ok},
                            {"contraction", v.contraction},
                            {"reassociation", v.reassociation},
                            {"flushes_subnormals", v.flushes_subnormals},
                            {"fma_fused", v.fma_fused},
                            {"soft_ok", v.soft_ok},
                            {"div_cases", v.div_cases},
                            {"sqrt_cases", v.sqrt_cases},
                            {"other_cases", v.other_cases},
                            {"div_failures", v.div_failures},
                            {"sqrt_failures", v.sqrt_failures},
                            {"other_failures", v.other_failures},
                            {"first_failure", v.first_failure},
                            {"probe_ms", v.probe_ms},
                            {"cached", v.cached}};
  return j.dump();
}

std::optional<Fp64Verdict> verdict_from_json(const std::string& text) {
  try {
    const nlohmann::json j = nlohmann::json::parse(text);
    Fp64Verdict v;
    v.key = j.at("key").get<std::string>();
    v.div_ok = j.at("div_ok").get<bool>();
    v.sqrt_ok = j.at("sqrt_ok").get<bool>();
    v.contraction = j.at("contraction").get<bool>();
    v.reassociation = j.at("reassociation").get<bool>();
    v.flushes_subnormals = j.at("flushes_subnormals").get<bool>();
    v.fma_fused = j.at("fma_fused").get<bool>();
    v.soft_ok = j.at("soft_ok").get<bool>();
    v.div_cases = j.at("div_cases").get<std::int64_t>();
    v.sqrt_cases = j.at("sqrt_cases").get<std::int64_t>();
    v.other_cases = j.at("other_cases").get<std::int64_t>();
    v.div_failures = j.at("div_failures").get<std::int64_t>();
    v.sqrt_failures = j.at("sqrt_failures").get<std::int64_t>();
    v.other_failures = j.at("other_failures").get<std::int64_t>();
    v.first_failure = j.at("first_failure").get<std::string>();
    v.probe_ms = j.at("probe_ms").get<double>();
    v.cached = j.at("cached").get<bool>();
    return v;
  } catch (const nlohmann::json::exception&) {
    return std::nullopt;
  }
}

std::string describe_verdict(const Fp64Verdict& v) {
  std::ostringstream o;
  o << "division " << (v.div_ok ? "correctly rounded" : "NOT correctly rounded") << ", sqrt "
    << (v.sqrt_ok ? "correctly rounded" : "NOT correctly rounded") << ", "
    << (v.contraction ? "contracts precise a*b+c" : "no contraction") << ", "
    << (v.reassociation ? "reassociates" : "no reassociation") << ", "
    << (v.flushes_subnormals ? "flushes subnormals" : "keeps subnormals") << ", fma "
    << (v.fma_fused ? "fused" : "not fused") << ", soft division " << (v.soft_ok ? "matches" : "DIFFERS") << " ("
    << (v.div_cases + v.sqrt_cases + v.other_cases) << " cases, " << v.probe_ms << " ms" << (v.cached ? ", cached" : "")
    << ")";
  if (!v.first_failure.empty()) o << "; first mismatch: " << v.first_failure;
  return o.str();
}

}  // namespace shoal::gpu
