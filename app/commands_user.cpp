// shoal plot / render / new / scenes: pictures of finished runs, and scene files for new users.
#include "app/commands_user.hpp"

#include "app/commands_devices.hpp"

#include <toml++/toml.h>
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include "scene/scene.hpp"
#include "scene/scene_schema.hpp"
#ifdef SHOAL_HAVE_RENDER
#include "render/replay.hpp"
#endif

namespace fs = std::filesystem;

namespace shoal::app {

namespace {

constexpr const char* kUserCommands[] = {"plot", "render", "new", "scenes"};

// Where the shipped scenes are: $SHOAL_SCENES, else the source tree this binary was built from.
fs::path scenes_dir() {
  const char* env = std::getenv("SHOAL_SCENES");
  return env != nullptr && *env != '\0' ? fs::path(env) : fs::path(SHOAL_SCENES_DIR);
}

// The commented template `shoal new` writes: the keys a new scene usually sets, uncommented,
// then every other key commented out with its default, unit and meaning.
std::string scene_template(const std::string& name) {
  const std::vector<std::string> active = {"scene.name",     "scene.description", "scene.seed",
                                           "scene.duration", "fleet.count",       "food.x",
                                           "food.y",         "predator.enabled"};
  sim::SceneParams d;
  d.scene.name = name;
  d.scene.description = "describe the scene here (shoal scenes lists this line)";
  d.scene.duration = 60;
  std::string o = "# " + name + ".toml: a shoal scene. Run it with\n#   shoal run " + name + ".toml --video " + name +
                  ".mp4\n# Every key is optional; the commented lines show the defaults. The full list with ranges is\n"
                  "# docs/scene-reference.md (or `shoal keys`). Lengths in m, times in s, angles in degrees.\n";
  std::string section;
  for (const sim::KeySpec& k : sim::scene_keys()) {
    const std::string sec(k.key.substr(0, k.key.find('.')));
    if (sec != section) {
      section = sec;
      o += "\n[" + section + "]\n";
    }
    const bool on = std::find(active.begin(), active.end(), std::string(k.key)) != active.end();
    std::string unit = k.unit.empty() || k.unit == "1" ? "" : " [" + std::string(k.unit) + "]";
    std::string line =
        std::string(on ? "" : "# ") + std::string(k.key.substr(k.key.find('.') + 1)) + " = " + sim::value_text(k, d);
    line.resize(std::max<std::size_t>(line.size() + 1, 34), ' ');
    o += line + "# " + std::string(k.doc) + unit + "\n";
  }
  o += "\n# fleet.layout = \"list\" takes the agents from tables like this one instead of the lattice:\n"
       "# [[agents]]\n# x = 0.0\n# y = 0.0\n# theta_deg = 0.0\n# ref_x = 0.0\n# ref_y = 0.0\n# ref_theta_deg = 0.0\n"
       "# ref_v = 1.0\n# ref_w = 0.0\n";
  return o;
}

void cmd_new(const std::string& name_in, bool force) {
  fs::path path = name_in;
  if (path.extension() != ".toml") path += ".toml";
  const std::string name = path.stem().string();
  if (auto why = sim::text_problem(*sim::find_key("scene.name"), name); !why.empty())
    throw sim::SceneError("shoal new " + name_in + ": the scene name " + why);
  if (fs::exists(path) && !force) throw std::runtime_error(path.string() + ": file exists (use --force to replace it)");
  const std::string text = scene_template(name);
  sim::parse_scene(text, path.string());  // the template must itself be a valid scene
  const fs::path tmp = path.string() + ".partial";
  {
    std::ofstream out(tmp, std::ios::binary);
    out << text;
    if (!out.flush()) {
      std::error_code ec;
      fs::remove(tmp, ec);
      throw std::runtime_error(path.string() + ": cannot write");
    }
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) throw std::runtime_error(path.string() + ": cannot write: " + ec.message());
  std::printf("scene: %s (run it with: shoal run %s)\n", path.c_str(), path.c_str());
}

void cmd_scenes() {
  const fs::path dir = scenes_dir();
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) throw std::runtime_error(dir.string() + ": no scenes folder (set SHOAL_SCENES)");
  std::vector<std::pair<std::string, std::string>> rows;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    if (!e.is_regular_file() || e.path().extension() != ".toml") continue;
    std::string description;
    try {
      const toml::table t = toml::parse_file(e.path().string());
      description = t["scene"]["description"].value_or(std::string());
    } catch (const toml::parse_error&) {
      description = "(not valid TOML)";
    }
    rows.emplace_back(fs::relative(e.path(), dir).string(), description);
  }
  std::sort(rows.begin(), rows.end());
  std::size_t w = 0;
  for (const auto& r : rows) w = std::max(w, r.first.size());
  std::printf("scenes in %s:\n", dir.c_str());
  for (const auto& [file, description] : rows)
    std::printf("  %-*s  %s\n", static_cast<int>(w), file.c_str(), description.c_str());
}

}  // namespace

void add_user_commands(CLI::App& app) {
  struct Args {
    std::string dir, video, frames, camera, color_by, draw, name;
    bool force = false;
  };
  auto a = std::make_shared<Args>();

  CLI::App* plot = app.add_subcommand("plot", "redraw the plots of a finished run from its CSV or HDF5 files");
  plot->add_option("dir", a->dir, "output folder of the run")->required();
  plot->callback([a] {
#ifdef SHOAL_HAVE_RENDER
    for (const fs::path& f : render::replot_run(a->dir)) std::printf("plot: %s\n", f.c_str());
#else
    throw std::runtime_error("shoal plot: this build has no renderer");
#endif
  });

  CLI::App* render = app.add_subcommand("render", "render a finished run again from its stored trajectory");
  render->add_option("dir", a->dir, "output folder of the run")->required();
  render->add_option("--video", a->video, "write an MP4 video");
  render->add_option("--frames", a->frames, "write the frames as PNG files into this folder");
  render->add_option("--camera", a->camera,
                     "fixed, fit, follow (the centroid) or action (the predator and the agents near it) "
                     "(default: the run's video.camera)");
  render->add_option(
      "--color-by", a->color_by,
      "mode, speed, tracking_error, heading, food_estimate_error or predator_estimate_error "
      "(the estimate errors need a run with output.estimates = true; default: the run's video.color_by)");
  render->add_option("--draw", a->draw,
                     "auto, points or density (a density field for sub-pixel fleets; default: the run's video.draw)");
  render->add_flag("--force", a->force, "replace an existing --video file");
  render->callback([a] {
#ifdef SHOAL_HAVE_RENDER
    render::ReplayOptions o;
    o.mp4 = a->video;
    o.frames_dir = a->frames;
    o.camera = a->camera;
    o.color_by = a->color_by;
    o.draw = a->draw;
    o.force = a->force;
    const std::int64_t frames = render::render_run(a->dir, o);
    if (!o.mp4.empty()) std::printf("video: %s (%lld frames)\n", o.mp4.c_str(), static_cast<long long>(frames));
    if (!o.frames_dir.empty()) std::printf("frames: %s\n", o.frames_dir.c_str());
#else
    throw std::runtime_error("shoal render: this build has no renderer");
#endif
  });

  CLI::App* make = app.add_subcommand("new", "write a commented scene template NAME.toml");
  make->add_option("name", a->name, "scene name or file (NAME or NAME.toml)")->required();
  make->add_flag("--force", a->force, "replace an existing file");
  make->callback([a] { cmd_new(a->name, a->force); });

  CLI::App* scenes = app.add_subcommand("scenes", "list the shipped scenes with their descriptions");
  scenes->callback([] { cmd_scenes(); });
  add_devices_command(app);  // shoal devices (app/commands_devices.cpp)
}

bool is_user_command(const CLI::App& app) {
  for (const char* name : kUserCommands)
    if (app.got_subcommand(name)) return true;
  return false;
}

}  // namespace shoal::app
