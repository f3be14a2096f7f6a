// shoal: the command line. Parses arguments, loads the scene, runs it, prints one line on failure.
#include <omp.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "app/commands_user.hpp"
#include "core/alloc_error.hpp"
#include "core/folder_lock.hpp"
#include "core/input_file.hpp"
#include "core/output.hpp"
#include "io/checkpoint.hpp"
#include "run/run.hpp"
#include "run/run_folder.hpp"
#include "scene/scene.hpp"
#include "scene/scene_schema.hpp"
#include "shoal/version.hpp"
#include "sim/memory_estimate.hpp"
#include "sim/simulation.hpp"
#include "sweep/sweep.hpp"
#ifdef SHOAL_HAVE_GPU
#include "gpu/gpu_backend.hpp"
#include "gpu/preflight.hpp"
#endif
#ifdef SHOAL_HAVE_MPI_RUN
#include "mpi/run_session.hpp"
#endif
#ifdef SHOAL_HAVE_RENDER
#include "render/plots.hpp"
#include "render/render_error.hpp"
#include "render/video_recorder.hpp"
#endif

namespace fs = std::filesystem;
using namespace shoal;

namespace {

#ifdef SHOAL_HAVE_RENDER
// The video recorder as a run observer.
class VideoObserver final : public sim::RunObserver {
 public:
  VideoObserver(const sim::SceneParams& p, const fs::path& mp4, const fs::path& frames)
      : rec_(p, mp4, frames), mp4_(mp4), frames_dir_(frames) {}
  bool wants_frames() const override { return true; }
  bool draws_from_device() const override { return rec_.draws_from_device(); }
  void on_frame(const sim::FrameView& f) override { rec_.add_frame(f); }
  std::vector<sim::OutputFile> finish(sim::RunStatus) override {
    // issue 15, class 12: ffmpeg stopped by the same signal is a note, not an error.
    if (const std::string note = rec_.finish(); !note.empty()) std::fprintf(stderr, "shoal: note: %s\n", note.c_str());
    std::vector<sim::OutputFile> files;
    if (!mp4_.empty()) files.push_back({mp4_, "video"});
    std::error_code ec;
    if (!frames_dir_.empty())
      for (const fs::directory_entry& e : fs::directory_iterator(frames_dir_, ec))
        if (e.path().extension() == ".png") files.push_back({e.path(), "frame"});
    return files;
  }
  std::int64_t frames() const { return rec_.frames(); }

 private:
  render::VideoRecorder rec_;
  fs::path mp4_, frames_dir_;
};

// The plots, drawn from the committed CSVs when the run ends (complete or interrupted).
class PlotObserver final : public sim::RunObserver {
 public:
  PlotObserver(const fs::path& dir, const sim::SceneParams& p) : dir_(dir), p_(p) {}
  bool wants_frames() const override { return false; }
  std::vector<sim::OutputFile> finish(sim::RunStatus status) override {
    std::vector<sim::OutputFile> files;
    if (status == sim::RunStatus::kFailed) return files;
    for (const fs::path& f : render::write_plots(dir_, p_)) files.push_back({f, "plot"});
    return files;
  }

 private:
  fs::path dir_;
  const sim::SceneParams& p_;
};
#endif

// Before a resume: the previous record's plots are out of date whatever happens next (they are
// drawn again at the end when plots are on), and its video segments are carried into the new
// record when they still exist.
std::vector<sim::OutputFile> previous_files_for_resume(const fs::path& dir) {
  std::vector<sim::OutputFile> keep;
  for (const sim::OutputFile& f : sim::recorded_files(dir)) {
    std::error_code ec;
    if (f.role == "plot")
      fs::remove(f.path, ec);
    else if ((f.role == "video" || f.role == "frame") && fs::exists(f.path, ec))
      keep.push_back(f);
  }
  return keep;
}

// Progress on stderr: a bar with ETA on a terminal, a plain line every 10% otherwise.
sim::ProgressFn make_progress(bool quiet) {
  if (quiet) return {};
  const bool tty = ::isatty(2) != 0;
  return [tty, last_decile = -1](std::int64_t done, std::int64_t all, double wall) mutable {
    const double frac = static_cast<double>(done) / static_cast<double>(all);
    const double eta = done > 0 ? wall * (1.0 - frac) / frac : 0.0;
    if (tty) {
      const int width = 30, fill = static_cast<int>(frac * width);
      std::fprintf(stderr, "\r[%.*s%*s] %3.0f%%  step %lld/%lld  %.1f s, ETA %.1f s", fill,
                   "##############################", width - fill, "", 100.0 * frac, static_cast<long long>(done),
                   static_cast<long long>(all), wall, eta);
      if (done == all) std::fputc('\n', stderr);
    } else {
      const int decile = static_cast<int>(frac * 10.0);
      if (decile != last_decile) {
        last_decile = decile;
        std::fprintf(stderr, "progress: %3.0f%% (step %lld/%lld, %.1f s elapsed, ETA %.1f s)\n", 100.0 * frac,
                     static_cast<long long>(done), static_cast<long long>(all), wall, eta);
      }
    }
  };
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
  shoal::app::add_sweep_command(app);  // shoal sweep PLAN.toml (sweep/sweep.cpp)

  std::string scene_path;
  std::vector<std::string> sets;
  std::string out_dir, video_path, frames_dir;
  int threads = 0;
  bool force = false, no_plots = false, quiet = false;
  std::int64_t checkpoint_every = 0;
  std::string resume_dir;
  std::string backend;  // run and resume --backend

  CLI::App* run = app.add_subcommand("run", "run a scene and write its outputs into a folder");
  run->add_option("scene", scene_path, "scene file (TOML)")->required();
  run->add_option("--out", out_dir, "output folder (default: runs/<scene name>)");
  // Each --set takes exactly one value, so `run --set k=v SCENE` keeps SCENE as the scene.
  run->add_option("--set", sets, "override a scene key, KEY=VALUE (repeatable; same checks as the file)")
      ->allow_extra_args(false);
  std::optional<std::int64_t> seed;
  run->add_option("--seed", seed, "shortcut for --set scene.seed=N");
  run->add_option("--threads", threads, "OpenMP threads (default: all cores)")->check(CLI::Range(1, 1024));
  run->add_flag("--force", force, "replace the results in a non-empty output folder");
  run->add_option("--video", video_path, "write an MP4 video of the run");
  run->add_option("--frames", frames_dir, "write the video frames as PNG files into this folder");
  run->add_flag("--no-plots", no_plots, "do not write PNG plots");
  run->add_flag("--quiet", quiet, "no progress output");
  run->add_option("--backend", backend, "where the step runs: cpu or gpu (the same as --set scene.backend=...)")
      ->check(CLI::IsMember({"cpu", "gpu"}));
  run->add_option("--checkpoint-every", checkpoint_every,
                  "write DIR/checkpoint.bin every K navigation steps (always written on SIGINT/SIGTERM)")
      ->check(CLI::Range(std::int64_t{1}, std::int64_t{1000000000000}));

  CLI::App* resume = app.add_subcommand("resume", "continue an interrupted run from DIR/checkpoint.bin");
  resume->add_option("dir", resume_dir, "output folder of the interrupted run")->required();
  resume->add_option("--threads", threads, "OpenMP threads (default: all cores)")->check(CLI::Range(1, 1024));
  resume->add_option("--checkpoint-every", checkpoint_every, "checkpoint every K navigation steps")
      ->check(CLI::Range(std::int64_t{1}, std::int64_t{1000000000000}));
  resume->add_option("--video", video_path,
                     "record the resumed part as a new MP4 (a video cannot be continued byte for byte)");
  resume->add_option("--frames", frames_dir, "write the resumed part's video frames as PNG files into this folder");
  resume->add_flag("--force", force, "replace an existing --video file");
  resume->add_flag("--no-plots", no_plots, "do not write PNG plots");
  resume->add_flag("--quiet", quiet, "no progress output");
  resume
      ->add_option("--backend", backend,
                   "continue on this backend, cpu or gpu (checkpoints are backend-independent: same bits)")
      ->check(CLI::IsMember({"cpu", "gpu"}));

  CLI::App* validate = app.add_subcommand("validate", "check a scene file and print its resolved size");
  validate->add_option("scene", scene_path, "scene file (TOML)")->required();
  validate->add_option("--set", sets, "override a scene key, KEY=VALUE")->allow_extra_args(false);
  validate->add_option("--seed", seed, "shortcut for --set scene.seed=N");

  CLI::App* help = app.add_subcommand("help", "print this help");

  bool markdown = false;
  CLI::App* keys = app.add_subcommand("keys", "list every scene key with its type, range, unit and default");
  keys->add_flag("--markdown", markdown, "print docs/scene-reference.md");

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

  if (*help) {
    app.clear();  // otherwise CLI11 prints the help of the parsed subcommand, "help" itself
    std::cout << app.help();
    return 0;
  }
  try {
#ifdef SHOAL_HAVE_MPI_RUN
    if ((*run || *resume) && mpi::under_mpirun()) mpi::quiet_other_ranks();  // an error is printed once, by rank 0
#endif
    // issue 15: a path with a control character is refused before anything is read or created.
    for (const auto& [what, path] : {std::pair<const char*, const std::string*>{"scene", &scene_path},
                                     {"--out", &out_dir},
                                     {"--video", &video_path},
                                     {"--frames", &frames_dir},
                                     {"resume folder", &resume_dir}})
      if (!path->empty())
        if (const std::string why = sim::path_problem(what, *path); !why.empty()) throw sim::SceneError(why);
    if (*keys) {
      if (markdown) {
        std::cout << sim::scene_reference_markdown();
      } else {
        sim::SceneParams d;
        for (const sim::KeySpec& k : sim::scene_keys())
          std::cout << k.key << " = " << sim::value_text(k, d) << "  [" << k.unit << "] " << k.doc << "\n";
      }
      return 0;
    }
    std::optional<sim::Checkpoint> checkpoint;
    if (*resume) {
      checkpoint = sim::read_checkpoint(fs::path(resume_dir) / sim::kCheckpointName);
      if (checkpoint->git_revision != kGitRevision)
        std::fprintf(stderr,
                     "shoal: warning: the checkpoint was written by build %s, this is %s; the continuation is "
                     "bitwise the same only with the same build\n",
                     checkpoint->git_revision.c_str(), kGitRevision);
    }
    if (seed) sets.push_back("scene.seed=" + std::to_string(*seed));
    if (!backend.empty()) sets.push_back("scene.backend=" + backend);
    const sim::Scene scene = checkpoint ? checkpoint->scene(fs::path(resume_dir) / sim::kCheckpointName, backend)
                                        : sim::load_scene(scene_path, sets);
    sim::check_sizes(scene);
    if (*validate) {
      std::printf("%s: ok (%lld agent%s, %lld steps of %.3g s, %lld substeps each, about %llu MiB)\n",
                  scene_path.c_str(), static_cast<long long>(scene.agent_count()), scene.agent_count() == 1 ? "" : "s",
                  static_cast<long long>(scene.steps()), scene.params.scene.dt,
                  static_cast<long long>(scene.params.scene.substeps),
                  static_cast<unsigned long long>(sim::estimated_memory_bytes(scene.params) >> 20));
      return 0;
    }
    // Under mpirun: one run split over the ranks (mpi/run_session.hpp); rank 0 goes on below.
#ifdef SHOAL_HAVE_MPI_RUN
    if (mpi::under_mpirun())
      if (const int code = mpi::enter_run(scene); code >= 0) return code;
#else
    if (const char* ranks = std::getenv("OMPI_COMM_WORLD_SIZE"); ranks && std::atoi(ranks) > 1) {
      if (const char* r = std::getenv("OMPI_COMM_WORLD_RANK"); r == nullptr || std::atoi(r) == 0)  // once
        std::fprintf(stderr,
                     "shoal: error: %s under mpirun with %s ranks: this build has no MPI (install "
                     "libopenmpi-dev and reconfigure)\n",
                     *resume ? "resume" : "run", ranks);
      return 1;
    }
#endif
#ifdef SHOAL_HAVE_GPU
    // The GPU backend's refusals (scene, context, memory), one line each, before the folder is
    // touched; the context made here is the one the backend and the renderer then share.
    gpu::Preflight gpu_preflight;
    if (scene.params.scene.backend == sim::BackendKind::kGpu) {
      gpu_preflight = gpu::preflight(scene.params);
      for (const std::string& note : gpu_preflight.notes) std::fprintf(stderr, "shoal: note: %s\n", note.c_str());
    }
#endif
    if (threads > 0) omp_set_num_threads(threads);
    sim::RunOptions opt;
    opt.out_dir = checkpoint        ? fs::path(resume_dir)
                  : out_dir.empty() ? fs::path("runs") / scene.params.scene.name
                                    : fs::path(out_dir);
    opt.checkpoint_every = checkpoint_every;
    opt.resume = checkpoint ? &*checkpoint : nullptr;
    opt.threads = threads > 0 ? threads : omp_get_max_threads();
    opt.command_line = joined(argc, argv);
    const bool plots = scene.params.output.plots && !no_plots;
#ifndef SHOAL_HAVE_RENDER
    if (!video_path.empty() || !frames_dir.empty() || plots) {
      std::fprintf(stderr, "shoal: error: --video/--frames/plots: this build has no renderer (use --no-plots)\n");
      return 1;
    }
#endif
    if (!video_path.empty() && fs::exists(video_path) && !force)
      throw sim::OutputError(video_path + ": file exists (use --force to replace it)");
    // The folder first (the video may live in it); a resume continues its folder as it is.
    // issue 15: one process writes a folder. The lock is taken before the folder is checked or
    // changed, and held until shoal exits; a second run or resume gets one line, exit 1.
    std::optional<sim::FolderLock> lock;
    {
      std::error_code ec;
      if (!checkpoint && !fs::exists(opt.out_dir, ec)) fs::create_directories(opt.out_dir, ec);
      if (fs::is_directory(opt.out_dir, ec)) lock.emplace(opt.out_dir);
    }
    // issue 15: a resume checks that the checkpoint belongs to this folder's outputs (run id,
    // lengths, SHA-256) before anything in it is touched; a refusal is exit 2, the folder as found.
    std::optional<sim::ResumeCheck> verified;
    if (checkpoint) verified = sim::check_resume_folder(scene, opt.out_dir, *checkpoint);
    opt.verified = verified ? &*verified : nullptr;
    std::vector<sim::OutputFile> carried;  // a resumed video keeps its first segment
    if (checkpoint)
      carried = previous_files_for_resume(opt.out_dir);
    else
      for (const std::string& note : sim::prepare_output_dir(opt.out_dir, force))
        std::fprintf(stderr, "shoal: note: %s\n", note.c_str());
    std::vector<sim::RunObserver*> observers;
#ifdef SHOAL_HAVE_RENDER
    std::unique_ptr<VideoObserver> video;
    if (!video_path.empty() || !frames_dir.empty()) {
      video = std::make_unique<VideoObserver>(scene.params, video_path, frames_dir);
      observers.push_back(video.get());
    }
    std::unique_ptr<PlotObserver> plotter;
    if (plots) {
      plotter = std::make_unique<PlotObserver>(opt.out_dir, scene.params);
      observers.push_back(plotter.get());
    }
#endif
    opt.earlier_files = carried;
    sim::install_stop_handlers();
    sim::set_stop_record_dir(opt.out_dir);
    const sim::RunResult r = sim::run_scene(scene, opt, observers, make_progress(quiet));
    if (r.status == sim::RunStatus::kFailed) {
      std::fprintf(stderr, "shoal: error: %s\n", r.error.c_str());
      return 1;
    }
    if (r.status == sim::RunStatus::kInterrupted) {
      std::fprintf(stderr,
                   "shoal: interrupted by %s after navigation step %lld of %lld; outputs are valid so far and "
                   "%s holds a checkpoint (continue with: shoal resume %s)\n",
                   r.signal == SIGTERM ? "SIGTERM" : "SIGINT", static_cast<long long>(r.steps),
                   static_cast<long long>(r.total_steps), (opt.out_dir / sim::kCheckpointName).c_str(),
                   opt.out_dir.c_str());
    } else {
      for (const std::string& line : sim::summary_lines(scene, r)) std::printf("%s\n", line.c_str());
    }
#ifdef SHOAL_HAVE_RENDER
    if (video && !video_path.empty())
      std::printf("video: %s (%lld frames)\n", video_path.c_str(), static_cast<long long>(video->frames()));
    if (video && !frames_dir.empty()) std::printf("frames: %s\n", frames_dir.c_str());
#endif
    for (const sim::OutputFile& f : r.files)
      if (f.role == "plot") std::printf("plot: %s\n", f.path.c_str());
    if (r.status == sim::RunStatus::kInterrupted) return 128 + r.signal;  // 130 SIGINT, 143 SIGTERM
    std::printf("outputs: %s\n", opt.out_dir.string().c_str());
    return 0;
  } catch (const sim::CheckpointError& e) {
    std::fprintf(stderr, "shoal: error: %s\n", e.what());
    return 2;
  } catch (const sim::SceneError& e) {
    std::fprintf(stderr, "shoal: error: %s\n", e.what());
    return 2;
  } catch (const std::bad_alloc& e) {
    // issue 15: say how much could not be allocated (sim::AllocationError) rather than "std::bad_alloc".
    std::fprintf(stderr,
                 "shoal: error: out of memory: %s (raise the memory limit, ulimit -v, or make the fleet "
                 "smaller)\n",
                 dynamic_cast<const sim::AllocationError*>(&e) ? e.what() : "an allocation failed");
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "shoal: error: %s\n", e.what());
    return 1;
  }
}
