// shoal: the command line. Parses the arguments and dispatches: `run` and `resume` to the session
// (run/session.hpp) with this build's hooks (the MPI ranks, the GPU preflight, the renderer's
// observers), `validate` and `keys` here, the others to their own callbacks.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <optional>
#include <string>
#include <vector>

#include "app/commands_user.hpp"
#include "core/input_file.hpp"
#include "run/session.hpp"
#include "scene/scene.hpp"
#include "scene/scene_schema.hpp"
#include "shoal/version.hpp"
#include "sim/memory_estimate.hpp"
#include "sweep/sweep.hpp"
#ifdef SHOAL_HAVE_GPU
#include "gpu/gpu_backend.hpp"
#include "gpu/preflight.hpp"
#endif
#ifdef SHOAL_HAVE_MPI_RUN
#include "mpi/run_session.hpp"
#endif
#ifdef SHOAL_HAVE_RENDER
#include "render/run_observers.hpp"
#endif

using namespace shoal;

namespace {

// What the command line holds once parsed.
struct Args {
  sim::SessionOptions session;  // run and resume
  std::optional<std::int64_t> seed;
  bool markdown = false;
  CLI::App *run = nullptr, *resume = nullptr, *validate = nullptr, *help = nullptr, *keys = nullptr;
};

void add_commands(CLI::App& app, Args& a) {
  sim::SessionOptions& s = a.session;
  CLI::App* run = a.run = app.add_subcommand("run", "run a scene and write its outputs into a folder");
  run->add_option("scene", s.scene_path, "scene file (TOML)")->required();
  run->add_option("--out", s.out_dir, "output folder (default: runs/<scene name>)");
  // Each --set takes exactly one value, so `run --set k=v SCENE` keeps SCENE as the scene.
  run->add_option("--set", s.sets, "override a scene key, KEY=VALUE (repeatable; same checks as the file)")
      ->allow_extra_args(false);
  run->add_option("--seed", a.seed, "shortcut for --set scene.seed=N");
  run->add_option("--threads", s.threads, "OpenMP threads (default: all cores)")->check(CLI::Range(1, 1024));
  run->add_flag("--force", s.force, "replace the results in a non-empty output folder");
  run->add_option("--video", s.video_path, "write an MP4 video of the run");
  run->add_option("--frames", s.frames_dir, "write the video frames as PNG files into this folder");
  run->add_flag("--no-plots", s.no_plots, "do not write PNG plots");
  run->add_flag("--quiet", s.quiet, "no progress output");
  run->add_option("--backend", s.backend, "where the step runs: cpu or gpu (the same as --set scene.backend=...)")
      ->check(CLI::IsMember({"cpu", "gpu"}));
  run->add_option("--checkpoint-every", s.checkpoint_every,
                  "write DIR/checkpoint.bin every K navigation steps (always written on SIGINT/SIGTERM)")
      ->check(CLI::Range(std::int64_t{1}, std::int64_t{1000000000000}));

  CLI::App* resume = a.resume = app.add_subcommand("resume", "continue an interrupted run from DIR/checkpoint.bin");
  resume->add_option("dir", s.resume_dir, "output folder of the interrupted run")->required();
  resume->add_option("--threads", s.threads, "OpenMP threads (default: all cores)")->check(CLI::Range(1, 1024));
  resume->add_option("--checkpoint-every", s.checkpoint_every, "checkpoint every K navigation steps")
      ->check(CLI::Range(std::int64_t{1}, std::int64_t{1000000000000}));
  resume->add_option("--video", s.video_path,
                     "record the resumed part as a new MP4 (a video cannot be continued byte for byte)");
  resume->add_option("--frames", s.frames_dir, "write the resumed part's video frames as PNG files into this folder");
  resume->add_flag("--force", s.force, "replace an existing --video file");
  resume->add_flag("--no-plots", s.no_plots, "do not write PNG plots");
  resume->add_flag("--quiet", s.quiet, "no progress output");
  resume
      ->add_option("--backend", s.backend,
                   "continue on this backend, cpu or gpu (checkpoints are backend-independent: same bits)")
      ->check(CLI::IsMember({"cpu", "gpu"}));

  CLI::App* validate = a.validate = app.add_subcommand("validate", "check a scene file and print its resolved size");
  validate->add_option("scene", s.scene_path, "scene file (TOML)")->required();
  validate->add_option("--set", s.sets, "override a scene key, KEY=VALUE")->allow_extra_args(false);
  validate->add_option("--seed", a.seed, "shortcut for --set scene.seed=N");

  a.help = app.add_subcommand("help", "print this help");
  a.keys = app.add_subcommand("keys", "list every scene key with its type, range, unit and default");
  a.keys->add_flag("--markdown", a.markdown, "print docs/scene-reference.md");
}

// shoal keys: every scene key with its default, or docs/scene-reference.md.
int keys_command(bool markdown) {
  if (markdown) {
    std::cout << sim::scene_reference_markdown();
  } else {
    sim::SceneParams d;
    for (const sim::KeySpec& k : sim::scene_keys())
      std::cout << k.key << " = " << sim::value_text(k, d) << "  [" << k.unit << "] " << k.doc << "\n";
  }
  return 0;
}

// shoal validate: the scene's checks and its resolved size.
int validate_command(const std::string& scene_path, const std::vector<std::string>& sets) {
  if (const std::string why = sim::path_problem("scene", scene_path); !why.empty()) throw sim::SceneError(why);
  const sim::Scene scene = sim::load_scene(scene_path, sets);
  sim::check_sizes(scene);
  std::printf("%s: ok (%lld agent%s, %lld steps of %.3g s, %lld substeps each, about %llu MiB)\n", scene_path.c_str(),
              static_cast<long long>(scene.agent_count()), scene.agent_count() == 1 ? "" : "s",
              static_cast<long long>(scene.steps()), scene.params.scene.dt,
              static_cast<long long>(scene.params.scene.substeps),
              static_cast<unsigned long long>(sim::estimated_memory_bytes(scene.params) >> 20));
  return 0;
}

// What the session's check before the folder leaves held for the run.
struct BackendHold {
#ifdef SHOAL_HAVE_GPU
  gpu::Preflight gpu;  // the context it made is the one the backend and the renderer then share
#endif
};

// The session's check before the folder is touched: under mpirun one run split over the ranks
// (mpi/run_session.hpp; rank 0 goes on with the session), then the GPU backend's refusals (scene,
// context, memory), one line each.
int backend_checks(const sim::Scene& scene, bool resume, BackendHold& hold) {
#ifdef SHOAL_HAVE_MPI_RUN
  (void)resume;
  if (mpi::under_mpirun())
    if (const int code = mpi::enter_run(scene); code >= 0) return code;
#else
  if (const char* ranks = std::getenv("OMPI_COMM_WORLD_SIZE"); ranks && std::atoi(ranks) > 1) {
    if (const char* r = std::getenv("OMPI_COMM_WORLD_RANK"); r == nullptr || std::atoi(r) == 0)  // once
      std::fprintf(stderr,
                   "shoal: error: %s under mpirun with %s ranks: this build has no MPI (install "
                   "libopenmpi-dev and reconfigure)\n",
                   resume ? "resume" : "run", ranks);
    return 1;
  }
#endif
#ifdef SHOAL_HAVE_GPU
  if (scene.params.scene.backend == sim::BackendKind::kGpu) {
    hold.gpu = gpu::preflight(scene.params);
    for (const std::string& note : hold.gpu.notes) std::fprintf(stderr, "shoal: note: %s\n", note.c_str());
  }
#else
  (void)scene, (void)hold;
#endif
  return -1;
}

// shoal run / shoal resume: the session with this build's hooks.
int session_command(const sim::SessionOptions& options) {
#ifdef SHOAL_HAVE_MPI_RUN
  try {
    if (mpi::under_mpirun()) mpi::quiet_other_ranks();  // an error is printed once, by rank 0
  } catch (const std::exception& e) {
    return sim::report_error(e);
  }
#endif
  BackendHold hold;
  sim::SessionHooks hooks;
  const bool resume = !options.resume_dir.empty();
  hooks.before_folder = [resume, &hold](const sim::Scene& scene) { return backend_checks(scene, resume, hold); };
#ifdef SHOAL_HAVE_RENDER
  hooks.observers = render::run_observers;
#endif
  return sim::run_session(options, hooks);
}

std::string joined(int argc, char** argv) {
  std::string s;
  for (int i = 0; i < argc; ++i) s += (i ? " " : "") + std::string(argv[i]);
  return s;
}

}  // namespace

int main(int argc, char** argv) {
#ifdef SHOAL_HAVE_GPU
  gpu::register_gpu_backend();  // scene.backend = "gpu"
#endif
  CLI::App app{"shoal: data-parallel simulator of nonholonomic UAV swarms (fish-prey navigation)"};
  app.set_version_flag("--version", std::string("shoal ") + kVersion + " (" + kGitRevision + ")");
  app.require_subcommand(1);
  Args a;
  shoal::app::add_sweep_command(app);  // shoal sweep PLAN.toml (sweep/sweep.cpp)
  add_commands(app, a);
  app::add_user_commands(app);  // plot, render, new, scenes (app/commands_user.cpp)
  try {
    app.parse(argc, argv);
    if (app::is_user_command(app)) return 0;  // done in its callback
  } catch (const sim::SceneError& e) {
    std::fprintf(stderr, "shoal: error: %s\n", e.what());
    return 2;
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "shoal: error: %s (see shoal --help)\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "shoal: error: %s\n", e.what());
    return 1;
  }
  if (*a.help) {
    app.clear();  // otherwise CLI11 prints the help of the parsed subcommand, "help" itself
    std::cout << app.help();
    return 0;
  }
  if (a.seed) a.session.sets.push_back("scene.seed=" + std::to_string(*a.seed));
  a.session.command_line = joined(argc, argv);
  if (*a.run || *a.resume) return session_command(a.session);
  try {
    if (*a.keys) return keys_command(a.markdown);
    return validate_command(a.session.scene_path, a.session.sets);  // the one command left
  } catch (const std::exception& e) {
    return sim::report_error(e);
  }
}
