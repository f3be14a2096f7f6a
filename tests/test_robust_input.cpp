// Hostile input (docs/robustness.md): paths with control characters, special, huge, deep or empty
// input files, control characters in --set values, checkpoints whose
// checksum is valid but whose contents are not (the reader's part), fonts, allocation
// failures, validate against run, ffmpeg URLs and the seed's maximum (the minor items).
#include <gtest/gtest.h>
#include <openssl/evp.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <string>
#include <vector>

#include "core/alloc_error.hpp"
#include "core/input_file.hpp"
#include "io/checkpoint.hpp"
#include "sim/column.hpp"
#include "sim/simulation.hpp"
#include "support.hpp"
#ifdef SHOAL_TEST_RENDER
#include "render/font_atlas.hpp"
#include "render/plots.hpp"
#include "render/render_error.hpp"
#include "render/video_encoder.hpp"
#endif

namespace fs = std::filesystem;
using namespace shoal;
using test::lines;
using test::Result;  // out: stdout and stderr together

namespace {

const std::string kSource = SHOAL_SOURCE_DIR;
const std::string kSingle = kSource + "/scenes/thesis/single_q1.toml";
const std::string kForage = kSource + "/scenes/thesis/forage_49.toml";
const char* kDejaVu = "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf";

// Runs argv[0] with the rest as arguments (no shell: any byte may be in an argument), with
// `env` added to the environment, in `cwd` when given; at most `timeout_s` seconds.
Result run(const std::vector<std::string>& argv, const std::vector<std::string>& env = {}, const fs::path& cwd = {},
           int timeout_s = 120) {
  int fds[2];
  EXPECT_EQ(pipe(fds), 0);
  const pid_t pid = fork();
  if (pid == 0) {
    dup2(fds[1], 1);
    dup2(fds[1], 2);
    close(fds[0]);
    close(fds[1]);
    if (!cwd.empty() && chdir(cwd.c_str()) != 0) _exit(126);
    for (const std::string& e : env) putenv(const_cast<char*>(e.c_str()));
    alarm(static_cast<unsigned>(timeout_s));  // a hang ends as SIGALRM, exit 128 + 14
    std::vector<char*> a;
    for (const std::string& s : argv) a.push_back(const_cast<char*>(s.c_str()));
    a.push_back(nullptr);
    execv(a[0], a.data());
    _exit(127);
  }
  close(fds[1]);
  std::string out;
  std::array<char, 4096> buf{};
  for (ssize_t n; (n = read(fds[0], buf.data(), buf.size())) > 0;) out.append(buf.data(), static_cast<std::size_t>(n));
  close(fds[0]);
  int status = 0;
  waitpid(pid, &status, 0);
  return {WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status), out};
}

Result run_shoal(std::vector<std::string> args, const std::vector<std::string>& env = {}, const fs::path& cwd = {}) {
  args.insert(args.begin(), SHOAL_BINARY);
  return run(args, env, cwd);
}

// shoal under `ulimit -v kib` (through sh; the arguments are plain here).
Result shoal_limited(long kib, const std::string& args) {
  return run({"/bin/sh", "-c", "ulimit -v " + std::to_string(kib) + "; exec " + SHOAL_BINARY + " " + args});
}

// A fresh, empty folder (created).
fs::path temp_dir(const std::string& name) {
  fs::path d = test::fresh_temp_dir("shoal_input_", name);
  fs::create_directories(d);
  return d;
}

bool contains(const std::string& s, const std::string& what) { return s.find(what) != std::string::npos; }

std::size_t entries(const fs::path& d) {
  std::size_t n = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(d)) ++n;
  return n;
}

void write(const fs::path& f, const std::string& text) { std::ofstream(f, std::ios::binary) << text; }

// One error line, the code, and the substring.
void expect_refused(const Result& r, int code, const std::string& substring, const std::string& what) {
  EXPECT_EQ(r.code, code) << what << "\n" << r.out;
  EXPECT_EQ(lines(r.out), 1u) << what << "\n" << r.out;
  EXPECT_EQ(r.out.rfind("shoal: error: ", 0), 0u) << what << "\n" << r.out;
  EXPECT_TRUE(contains(r.out, substring)) << what << ": wanted '" << substring << "' in\n" << r.out;
}

}  // namespace

// Class 4: a control character in any path is refused before anything is read or created.
TEST(RobustInput, PathsWithControlCharactersAreRefusedBeforeAnythingIsCreated) {
  const fs::path d = temp_dir("paths");
  const std::string evil = (d / "x\n' ; system 'touch MARK' ; '").string();
  struct Case {
    std::vector<std::string> args;
    std::string what;
  };
  const std::vector<Case> cases = {
      {{"run", kSingle, "--out", evil, "--quiet"}, "--out"},
      {{"run", kSingle, "--out", (d / "tab\tname").string(), "--quiet"}, "--out"},
      {{"run", kSingle, "--out", (d / "ok").string(), "--video", (d / "v\n.mp4").string(), "--quiet"}, "--video"},
      {{"run", kSingle, "--out", (d / "ok").string(), "--frames", (d / "f\x1b[31m").string(), "--quiet"}, "--frames"},
      {{"resume", (d / "r\rx").string()}, "resume folder"},
      {{"validate", (d / "scene\n.toml").string()}, "scene"},
  };
  write(d / "scene\n.toml", "[scene]\nduration = 3\n");  // exists: refused for its name, not as missing
  for (const Case& c : cases) {
    const std::size_t before = entries(d);
    const Result r = run_shoal(c.args);
    expect_refused(r, 2, c.what + " ", c.args[c.args.size() - 2]);
    EXPECT_TRUE(contains(r.out, "control character")) << r.out;
    EXPECT_EQ(entries(d), before) << "something was created for " << c.what;
  }
  EXPECT_FALSE(fs::exists(d / "MARK"));
  EXPECT_FALSE(fs::exists("MARK"));
  fs::remove_all(d);
}

#ifdef SHOAL_TEST_RENDER
// Class 4: the plot script never holds a path: a run folder whose name would break out of a
// gnuplot string (newline, quotes, backquotes, a leading '<' or '|') is only data to gnuplot.
TEST(RobustInput, PlotScriptTakesPathsAsDataNotAsScriptText) {
  const fs::path d = temp_dir("plots");
  const sim::Scene s = sim::load_scene(kForage, {"scene.duration=3"});
  const sim::Scene t = sim::load_scene(kSingle, {"scene.duration=3"});
  const std::vector<std::pair<std::string, const sim::Scene*>> names = {
      {"b\"`touch MARK2`\"' ; system 'touch MARK1' #", &t},
      {"a' . system('touch MARK1') . '", &s},
      {"<touch MARK3", &s},
      {"|touch MARK4", &t},
      {"<touch MARK6;", &t},  // the script's own path ("<touch MARK6;/.plots-N/plots.gp") was a command
  };
  // Names without '/': a command would run in the test's folder, where the marks are looked for.
  const fs::path cwd = fs::current_path();
  fs::current_path(d);
  for (const auto& [name, scene] : names) {
    const fs::path good = d / "good";
    fs::remove_all(good);
    const Result r = run_shoal({"run", scene == &s ? kForage : kSingle, "--out", good.string(), "--no-plots", "--quiet",
                                "--set", "scene.duration=3"});
    ASSERT_EQ(r.code, 0) << r.out;
    const fs::path evil = d / name;
    fs::rename(good, evil);
    const std::vector<fs::path> plots = render::write_plots(evil, scene->params);
    EXPECT_EQ(plots.size(), scene == &s ? 2u : 3u) << name;
    for (const fs::path& p : plots) EXPECT_GT(fs::file_size(p), 1000u) << p;
    // The same through a relative path starting with '<' or '|' (gnuplot's pipes).
    if (name[0] == '<' || name[0] == '|') {
      try {
        render::write_plots(fs::path(name), scene->params);
      } catch (const std::exception& e) {
        ADD_FAILURE() << name << ": " << e.what();
      }
    }
    fs::remove_all(evil);
  }
  // A newline in the folder's name (the campaign's example) is refused before gnuplot runs.
  const fs::path nl = d / "n'\nsystem 'touch MARK5'\n'";
  ASSERT_EQ(
      run_shoal({"run", kSingle, "--out", (d / "good").string(), "--no-plots", "--quiet", "--set", "scene.duration=3"})
          .code,
      0);
  fs::rename(d / "good", nl);
  try {
    render::write_plots(nl, t.params);
    ADD_FAILURE() << "plots written into a folder whose name holds a newline";
  } catch (const render::RenderError& e) {
    EXPECT_TRUE(contains(e.what(), "control character")) << e.what();
  }
  fs::current_path(cwd);
  for (const char* m : {"MARK1", "MARK2", "MARK3", "MARK4", "MARK5", "MARK6"})
    EXPECT_FALSE(fs::exists(d / m)) << m << " was created";
  fs::remove_all(d);
}
#endif

// Classes 5 and 6: a scene must be a regular, non-empty file below the size limit; devices,
// FIFOs and folders are refused at once (never read without limit, never waited on).
TEST(RobustInput, ScenesMustBeRegularNonEmptyFilesBelowTheLimit) {
  const fs::path d = temp_dir("scenes");
  ASSERT_EQ(mkfifo((d / "fifo.toml").c_str(), 0644), 0);
  write(d / "empty.toml", "");
  write(d / "blank.toml", "\n  \n# nothing here\n");
  {
    std::ofstream big(d / "big.toml");
    big << "[scene]\n";
  }
  fs::resize_file(d / "big.toml", sim::kSceneFileLimit + 1);  // sparse
  fs::create_directory(d / "folder.toml");
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"/dev/zero", "is a character device, not a regular file"},
      {"/dev/urandom", "is a character device, not a regular file"},
      {"/dev/null", "is a character device, not a regular file"},
      {(d / "fifo.toml").string(), "is a FIFO, not a regular file"},
      {(d / "folder.toml").string(), "is a directory, not a regular file"},
      {(d / "empty.toml").string(), "scene file is empty"},
      {(d / "blank.toml").string(), "scene file is empty"},
      {(d / "big.toml").string(), "scene file has 67108865 bytes, more than the limit of 64 MiB"},
      {(d / "missing.toml").string(), "no such scene file"},
  };
  for (const auto& [path, why] : cases) {
    expect_refused(run_shoal({"validate", path}), 2, path + ": ", path);
    const Result r = run_shoal({"run", path, "--out", (d / "out").string(), "--quiet"});
    expect_refused(r, 2, why, path);
    EXPECT_FALSE(fs::exists(d / "out")) << path << ": the output folder was created";
  }
  fs::remove_all(d);
}

// Class 5: a checkpoint must be a regular file too: a link to /dev/zero, a FIFO or a folder is
// refused at once, exit 2, and a checkpoint too large for the memory limit says so.
TEST(RobustInput, CheckpointsMustBeRegularFiles) {
  const fs::path d = temp_dir("ckp");
  const fs::path ck = d / "checkpoint.bin";
  auto resume = [&] { return run_shoal({"resume", d.string(), "--no-plots", "--quiet"}); };
  fs::create_symlink("/dev/zero", ck);
  expect_refused(resume(), 2, ck.string() + ": checkpoint is a character device, not a regular file", "/dev/zero");
  fs::remove(ck);
  ASSERT_EQ(mkfifo(ck.c_str(), 0644), 0);
  expect_refused(resume(), 2, ck.string() + ": checkpoint is a FIFO, not a regular file", "fifo");
  fs::remove(ck);
  fs::create_directory(ck);
  expect_refused(resume(), 2, ck.string() + ": checkpoint is a directory, not a regular file", "folder");
  fs::remove(ck);
  {
    std::ofstream f(ck);
    f << "SHOALCKP";
  }
  fs::resize_file(ck, 1ull << 30);  // 1 GiB, sparse, under a 400 MiB address-space limit
  const Result r = shoal_limited(400000, "resume " + d.string() + " --no-plots --quiet");
  expect_refused(r, 2, ck.string() + ": cannot read checkpoint: out of memory for its 1024 MiB", "1 GiB");
  fs::remove_all(d);
}

// Class 5: toml++ recursed once per part of a dotted key (a 40,000-part key overflowed the stack)
// and per nesting level: depth and length are bounded before it parses.
TEST(RobustInput, DeepAndLongKeysAreRefusedBeforeParsing) {
  const fs::path d = temp_dir("deep");
  std::string dotted = "[scene]\n", header = "[", arrays = "[scene]\nname = ", inline_tables = "[scene]\nx = ";
  for (int i = 0; i < 40000; ++i) {
    dotted += i ? ".a" : "a";
    header += i ? ".a" : "a";
    arrays += "[";
    inline_tables += "{a = ";
  }
  dotted += " = 1\n";
  header += "]\n";
  arrays += std::string(40000, ']') + "\n";
  inline_tables += "1" + std::string(40000, '}') + "\n";
  const std::vector<std::tuple<std::string, std::string, std::string>> cases = {
      {"dotted.toml", dotted, ":2: a dotted key with more than 16 parts (not parsed)"},
      {"header.toml", header, ":1: a dotted key with more than 16 parts (not parsed)"},
      {"arrays.toml", arrays, ":2: arrays, tables or inline tables nested more than 32 deep (not parsed)"},
      {"inline.toml", inline_tables, ":2: arrays, tables or inline tables nested more than 32 deep (not parsed)"},
      {"long.toml", "[scene]\n" + std::string(100000, 'k') + " = 1\n",
       ":2: a key or bare value longer than 1024 characters (not parsed)"},
  };
  for (const auto& [name, text, why] : cases) {
    write(d / name, text);
    expect_refused(run_shoal({"validate", (d / name).string()}), 2, (d / name).string() + why, name);
  }
  // Dots inside strings and comments are not key parts.
  write(d / "fine.toml",
        "[scene]\ndescription = \"" + std::string(100, '.') + "\" # " + std::string(100, '.') + "\nname = 'a.b.c'\n");
  EXPECT_EQ(run_shoal({"validate", (d / "fine.toml").string()}).code, 0);
  fs::remove_all(d);
}

// Class 9: --set values are stored one per line in checkpoints: a control character is refused
// when the run starts (nothing is created), not found out by the resume.
TEST(RobustInput, ControlCharactersInSetValuesAreRefusedWhenTheRunStarts) {
  const fs::path d = temp_dir("sets");
  for (const std::string& set : {std::string("scene.description=line one\nline two"), std::string("scene.name=a\tb"),
                                 std::string("scene.description=\x1b[2J"), std::string("scene.dt=0.3\n"),
                                 std::string("scene.description\n=x")}) {
    const Result r = run_shoal({"run", kSingle, "--out", (d / "out").string(), "--quiet", "--set", set});
    expect_refused(r, 2, "control characters are not allowed", set);
    EXPECT_FALSE(fs::exists(d / "out")) << set;
  }
  // The same value without the control character runs, and so does a newline in the scene file's
  // own description (the file is stored whole, not line by line).
  write(d / "scene.toml", "[scene]\nname = \"nl\"\ndescription = \"\"\"two\nlines\"\"\"\nduration = 3\n");
  const Result r = run_shoal({"run", (d / "scene.toml").string(), "--out", (d / "out").string(), "--quiet",
                              "--no-plots", "--set", "scene.description=line one, line two"});
  EXPECT_EQ(r.code, 0) << r.out;
  fs::remove_all(d);
}

// Minor: validate runs every check run does (two scenes passed validate and failed run).
TEST(RobustInput, ValidateRefusesWhatRunRefuses) {
  const fs::path d = temp_dir("validate");
  for (const char* f : {"agents_over_max.toml", "fit_camera_bounds.toml", "odd_width.toml"}) {
    const std::string scene = kSource + "/tests/corpus/" + f;
    const Result v = run_shoal({"validate", scene});
    const Result r = run_shoal({"run", scene, "--out", (d / "out").string(), "--quiet", "--no-plots"});
    expect_refused(v, 2, scene + ":", f);
    EXPECT_EQ(r.code, 2) << f;
    EXPECT_EQ(r.out, v.out) << f;
    EXPECT_FALSE(fs::exists(d / "out"));
  }
  fs::remove_all(d);
}

// Minor: a cross-key refusal names the line of the key (or the --set value) that caused it.
TEST(RobustInput, CrossKeyRefusalsCiteTheLine) {
  const fs::path d = temp_dir("lines");
  write(d / "s.toml", "[scene]\nname = \"x\"\nintegrator = \"rk4\"\n\n[control]\nlimits = true\n");
  expect_refused(run_shoal({"validate", (d / "s.toml").string()}), 2,
                 (d / "s.toml").string() + ":6: control.limits needs scene.integrator", "file");
  expect_refused(run_shoal({"validate", kSingle, "--set", "scene.integrator=rk4", "--set", "control.limits=true"}), 2,
                 "--set control.limits=true: control.limits needs scene.integrator", "--set");
  write(d / "t.toml", "[scene]\ndt = 0.5\n[video]\nframes_per_step = 7\n");
  expect_refused(run_shoal({"validate", (d / "t.toml").string()}), 2,
                 (d / "t.toml").string() + ":4: video.frames_per_step (7) must divide", "frames");
  fs::remove_all(d);
}

// Minor: the seed's documented maximum, 2^53, is its maximum (a double comparison let 2^53 + 1 by).
TEST(RobustInput, SeedAboveTheDocumentedMaximumIsRefused) {
  EXPECT_EQ(run_shoal({"validate", kSingle, "--set", "scene.seed=9007199254740992"}).code, 0);
  for (const char* v : {"9007199254740993", "9223372036854775807"})
    expect_refused(run_shoal({"validate", kSingle, "--set", std::string("scene.seed=") + v}), 2,
                   "must be in [0, 9007199254740992], got " + std::string(v), v);
}

// Minor: an allocation that fails says how much it asked for (a bare std::bad_alloc did not), and
// a scene larger than the address-space limit is refused before anything is allocated.
TEST(RobustInput, AllocationFailuresSayHowMuch) {
  try {
    sim::AlignedAllocator<double>().allocate(std::size_t{1} << 58);
    FAIL() << "allocated 2 EiB";
  } catch (const std::bad_alloc& e) {
    EXPECT_NE(dynamic_cast<const sim::AllocationError*>(&e), nullptr);
    EXPECT_TRUE(contains(e.what(), "could not allocate 2199023255552.0 MiB")) << e.what();
    EXPECT_TRUE(contains(e.what(), "a column of the simulation state")) << e.what();
  }
  const Result r = shoal_limited(300000, "validate " + kSource + "/scenes/scale/fleet_1m.toml");
  expect_refused(r, 2, "MiB, more than the address-space limit (ulimit -v) of 292 MiB", "ulimit");
}

namespace {

// A checkpoint with record `name` changed by `edit`, then re-sealed (length and SHA-256 made to
// fit): its checksum is valid, its contents are not.
std::string with_record(const std::string& ck, const std::string& name, const std::function<void(std::string&)>& edit) {
  std::string out = ck.substr(0, 24);
  std::size_t at = 24;
  const std::size_t end = ck.size() - 32;
  bool found = false;
  while (at < end) {
    std::uint16_t len = 0;
    std::memcpy(&len, ck.data() + at, 2);
    const std::string n = ck.substr(at + 2, len);
    std::uint64_t size = 0;
    std::memcpy(&size, ck.data() + at + 2 + len, 8);
    std::string value = ck.substr(at + 10 + len, size);
    at += 10 + len + size;
    if (n == name) {
      edit(value);
      found = true;
    }
    size = value.size();
    out.append(reinterpret_cast<const char*>(&len), 2);
    out += n;
    out.append(reinterpret_cast<const char*>(&size), 8);
    out += value;
  }
  EXPECT_TRUE(found) << name;
  const std::uint64_t length = out.size() - 24;
  std::memcpy(out.data() + 16, &length, 8);
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned int dn = 0;
  EVP_Digest(out.data(), out.size(), digest, &dn, EVP_sha256(), nullptr);
  out.append(reinterpret_cast<const char*>(digest), 32);
  return out;
}

std::string restore_error(const std::string& bytes) {
  try {
    const sim::Checkpoint c = sim::parse_checkpoint(bytes, "ck.bin");
    sim::Simulation s(c.scene("ck.bin"));
    sim::restore_simulation(s, c, "ck.bin");
  } catch (const sim::CheckpointError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

// Class 1 (the reader's part): records whose SHA-256 is valid but whose contents are not are
// refused: column lengths, modes, neighbour indices and counts, the predator's target, outputs.
TEST(RobustInput, CheckpointRecordsWithAValidChecksumButBadContentsAreRefused) {
  sim::Simulation a(test::repo_scene("thesis/predator_q1_49.toml", {"scene.duration=30"}));
  for (int i = 0; i < 3; ++i) a.step();
  sim::RunTotals p;
  p.samples.resize(3);
  p.outputs = {{"agents.csv", 100, std::string(64, 'a')},
               {"metrics.csv", 10, std::string(64, 'b')},
               {"predator.csv", 10, std::string(64, 'c')}};
  p.run_id = "0123456789abcdef0123456789abcdef";
  const std::string good = sim::checkpoint_bytes(a, p, "shoal run");
  ASSERT_EQ(restore_error(good), "");
  ASSERT_EQ(restore_error(with_record(good, "sim.substep", [](std::string&) {})), "");  // re-sealing alone is fine
  const std::vector<std::tuple<std::string, std::function<void(std::string&)>, std::string>> cases = {
      {"column.x", [](std::string& v) { v.resize(v.size() - 8); }, "column x has 48 entries for 49 agents"},
      {"column.theta", [](std::string& v) { v += std::string(8, '\0'); }, "column theta has 50 entries for 49 agents"},
      {"column.mode", [](std::string& v) { v[3] = 7; }, "agent 3 has mode 7"},
      {"column.caught", [](std::string& v) { v[5] = 9; }, "agent 5 has a capture flag of 9"},
      {"navigator.counts", [](std::string& v) { v[2] = 40; }, "agent 2 has 40 neighbours, more than navigation.n_max"},
      {"navigator.neighbors",
       [](std::string& v) {
         const std::int32_t bad = 4900;
         std::memcpy(v.data(), &bad, 4);
       },
       "agent 0 has a neighbour 4900 that is no agent"},
      {"predator.target",
       [](std::string& v) {
         const std::int64_t bad = 49;
         std::memcpy(v.data(), &bad, 8);
       },
       "the predator's target 49 is no agent"},
      {"output.0.name", [](std::string& v) { v = "../../etc/passwd"; }, "unknown output ../../etc/passwd"},
      {"output.1.name", [](std::string& v) { v = "agents.csv"; }, "output agents.csv recorded twice"},
      {"run.id", [](std::string& v) { v = "not-hex"; }, "the run id is not 32 hex digits"},
      {"output.0.sha256", [](std::string& v) { v[5] = 'Z'; }, "output agents.csv has no valid SHA-256"},
      {"state.n",
       [](std::string& v) {
         const std::uint64_t bad = 1ull << 40;
         std::memcpy(v.data(), &bad, 8);
       },
       "implausible agent count"},
  };
  for (const auto& [record, edit, why] : cases) {
    const std::string e = restore_error(with_record(good, record, edit));
    EXPECT_TRUE(contains(e, why)) << record << ": " << e;
    EXPECT_EQ(e.rfind("ck.bin: ", 0), 0u) << e;
  }
  // An unknown record whose name holds a newline: refused, and the message stays one line.
  std::string extra = good.substr(0, good.size() - 32);
  const std::string name = "x\ny";
  const auto len = static_cast<std::uint16_t>(name.size());
  const std::uint64_t zero = 0;
  extra.append(reinterpret_cast<const char*>(&len), 2);
  extra += name;
  extra.append(reinterpret_cast<const char*>(&zero), 8);
  extra += std::string(32, '\0');  // a digest slot for with_record to replace
  const std::string e = restore_error(with_record(extra, "sim.substep", [](std::string&) {}));
  EXPECT_EQ(e, "ck.bin: not a usable checkpoint: unknown record x\\ny (written by another version of shoal?)");
}

// The checkpoint seeds of the fuzz corpus are real checkpoints this build reads and restores (so
// the fuzzer starts from the accepted path, not only from refusals).
TEST(RobustInput, CheckpointFuzzSeedsAreAccepted) {
  int n = 0;
  for (const auto& e : fs::directory_iterator(kSource + "/fuzz/checkpoint_corpus")) {
    std::string bytes = sim::read_input_file(e.path(), "checkpoint", 1 << 24);
    EXPECT_EQ(restore_error(bytes), "") << e.path();
    ++n;
  }
  EXPECT_GE(n, 3);
}

#ifdef SHOAL_TEST_RENDER
// Class 5: fonts are read as regular files below a limit and parsed by FreeType: /dev/null,
// /etc/passwd, a folder and truncated fonts are one clear line, never a crash.
TEST(RobustInput, FontsAreValidated) {
  const fs::path d = temp_dir("fonts");
  ASSERT_TRUE(fs::exists(kDejaVu));
  std::ifstream in(kDejaVu, std::ios::binary);
  const std::string ttf((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  for (std::size_t cut : {std::size_t{12}, std::size_t{4096}, ttf.size() / 2, ttf.size() - 1000})
    write(d / ("cut_" + std::to_string(cut) + ".ttf"), ttf.substr(0, cut));
  auto error_of = [](const fs::path& f) {
    try {
      const std::vector<std::uint8_t> bytes = render::read_font_file(f, "hint");
      render::bake_font(bytes, 20.0f, 512, f.string());
    } catch (const render::RenderError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_EQ(error_of(kDejaVu), "");
  EXPECT_EQ(error_of("/dev/null"), "/dev/null: overlay font is a character device, not a regular file (hint)");
  EXPECT_EQ(error_of(d), d.string() + ": overlay font is a directory, not a regular file (hint)");
  EXPECT_EQ(error_of("/etc/passwd"),
            "overlay font /etc/passwd is not a usable font: not a TrueType or OpenType file (or a truncated one)");
  int refused = 0;
  for (const auto& e : fs::directory_iterator(d)) {
    const std::string m = error_of(e.path());
    refused += m.empty() ? 0 : 1;
    if (!m.empty()) {
      EXPECT_EQ(m.rfind("overlay font " + e.path().string() + " is not a usable font: ", 0), 0u) << m;
    }
  }
  EXPECT_GE(refused, 3);  // a font cut in its last kilobytes may still hold every ASCII glyph
  // Through the command line: one line, exit 1, no crash.
  for (const std::string& font :
       {std::string("/dev/null"), std::string("/etc/passwd"), (d / "cut_4096.ttf").string()}) {
    const Result r = run_shoal({"run", kForage, "--out", (d / "out").string(), "--video", (d / "v.mp4").string(),
                                "--no-plots", "--quiet", "--set", "scene.duration=3"},
                               {"SHOAL_FONT=" + font});
    expect_refused(r, 1, font, font);
    EXPECT_TRUE(contains(r.out, "overlay font")) << r.out;
    EXPECT_FALSE(fs::exists(d / "v.mp4"));
    fs::remove_all(d / "out");
  }
  fs::remove_all(d);
}

// Minor: --video pipe:1.mp4 (or any name ffmpeg would take for a protocol) is a file.
TEST(RobustInput, VideoNamedLikeAnFfmpegUrlIsAFile) {
  const fs::path d = temp_dir("url");
  EXPECT_EQ(render::ffmpeg_file_url(d / "pipe:1.mp4"), "file:" + (d / "pipe:1.mp4").string());
  for (const std::string& name : {std::string("pipe:1.mp4"), std::string("http:x.mp4")}) {
    const Result r = run_shoal({"run", kForage, "--out", "o", "--video", name, "--no-plots", "--quiet", "--force",
                                "--set", "scene.duration=3"},
                               {}, d);
    ASSERT_EQ(r.code, 0) << r.out;
    std::ifstream f(d / name, std::ios::binary);
    std::string head(8, '\0');
    f.read(head.data(), 8);
    EXPECT_EQ(head.substr(4, 4), "ftyp") << name << " is not an MP4 file";
  }
  fs::remove_all(d);
}
#endif
