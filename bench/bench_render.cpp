// Frames per second of the renderer at 1920x1080: draw + readback (VideoRecorder with no output)
// and draw + readback + H.264 encode (ffmpeg child), for 1e3, 1e5 and 1e6 agents; points against
// the density field (BM_DrawReadbackDraw).
// items_per_second is frames per second. Run: bench_render --benchmark_format=json
#include <benchmark/benchmark.h>

#include <unistd.h>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <numbers>
#include <random>
#include <vector>

#include "render/video_recorder.hpp"

namespace {

namespace fs = std::filesystem;

// A square lattice of n agents at the thesis spacing with random headings and a mix of modes.
struct Field {
  std::vector<double> x, y, theta;
  std::vector<std::uint8_t> mode;
  explicit Field(std::int64_t n) {
    const auto side = static_cast<std::int64_t>(std::ceil(std::sqrt(static_cast<double>(n))));
    std::mt19937_64 rng(42);
    std::uniform_real_distribution<double> u(-std::numbers::pi, std::numbers::pi);
    for (std::int64_t i = 0; i < n; ++i) {
      x.push_back(4.0 * static_cast<double>(i % side));
      y.push_back(4.0 * static_cast<double>(i / side));
      theta.push_back(u(rng));
      mode.push_back(static_cast<std::uint8_t>(i % 10 == 0 ? 1 : (i % 97 == 0 ? 2 : 0)));
    }
  }
  // Moves every agent a little so consecutive frames differ (the encoder sees motion).
  void advance() {
    for (std::size_t i = 0; i < x.size(); ++i) {
      x[i] += 0.3 * std::cos(theta[i]);
      y[i] += 0.3 * std::sin(theta[i]);
    }
  }
  shoal::sim::FrameView view(std::int64_t k) const {
    shoal::sim::FrameView f;
    f.x = x;
    f.y = y;
    f.theta = theta;
    f.mode = mode;
    f.t = 0.3 * static_cast<double>(k);
    f.step = k;
    f.has_predator = true;
    f.predator_x = x[x.size() / 2];
    f.predator_y = y[y.size() / 2];
    f.r_p = 12;
    f.has_food = true;
    f.food_x = x.back();
    f.food_y = y.back();
    f.counts.forage = static_cast<std::int64_t>(x.size());
    return f;
  }
};

shoal::sim::SceneParams hd_scene() {
  shoal::sim::SceneParams p;
  p.scene.name = "bench_render";
  p.video.width = 1920;
  p.video.height = 1080;
  p.video.fps = 30;
  p.video.camera = shoal::sim::CameraMode::kFit;
  p.video.trails = false;  // trails are capped at 50,000 agents; keep the three sizes comparable
  return p;
}

// Draw + readback: one recorder, one frame per iteration.
void BM_DrawReadback(benchmark::State& state) {
  Field field(state.range(0));
  auto p = hd_scene();
  p.video.msaa = state.range(1);
  std::int64_t frames = 0;
  shoal::render::VideoRecorder rec(p, {}, {});
  for (int k = 0; k < 3; ++k) rec.add_frame(field.view(k));  // warm-up: fill the readback ring
  for (auto _ : state) {
    field.advance();
    rec.add_frame(field.view(frames++));
  }
  rec.finish();
  state.SetItemsProcessed(frames);
  state.counters["agents"] = static_cast<double>(state.range(0));
}

// Draw + readback with the fleet as a density field (video.draw = density; msaa off) or as
// points, the same frames: what the density field costs over points.
void BM_DrawReadbackDraw(benchmark::State& state) {
  Field field(state.range(0));
  auto p = hd_scene();
  p.video.msaa = 1;
  p.video.draw = state.range(1) == 2 ? shoal::sim::DrawMode::kDensity : shoal::sim::DrawMode::kPoints;
  std::int64_t frames = 0;
  shoal::render::VideoRecorder rec(p, {}, {});
  for (int k = 0; k < 3; ++k) rec.add_frame(field.view(k));
  for (auto _ : state) {
    field.advance();
    rec.add_frame(field.view(frames++));
  }
  rec.finish();
  state.SetItemsProcessed(frames);
  state.counters["agents"] = static_cast<double>(state.range(0));
}

// End to end: each iteration records a whole clip of kClip frames to MP4, including ffmpeg's
// start and its drain at finish(), so frames still in x264's lookahead are paid for.
void BM_DrawReadbackEncode(benchmark::State& state) {
  constexpr int kClip = 60;
  Field field(state.range(0));
  auto p = hd_scene();
  p.video.msaa = state.range(1);
  const fs::path mp4 = fs::temp_directory_path() / ("shoal-bench-" + std::to_string(getpid()) + ".mp4");
  std::int64_t frames = 0;
  for (auto _ : state) {
    shoal::render::VideoRecorder rec(p, mp4, {});
    for (int k = 0; k < kClip; ++k) {
      field.advance();
      rec.add_frame(field.view(frames++));
    }
    rec.finish();
  }
  std::filesystem::remove(mp4);
  state.SetItemsProcessed(frames);
  state.counters["agents"] = static_cast<double>(state.range(0));
}

// Args: agents, msaa samples (4 = the scene default, 0 = none).
BENCHMARK(BM_DrawReadback)
    ->Args({1000, 4})
    ->Args({100000, 4})
    ->Args({1000000, 4})
    ->Args({100000, 0})
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond)
    ->MinTime(2.0);
// Args: agents, video.draw (1 = points, 2 = density).
BENCHMARK(BM_DrawReadbackDraw)
    ->Args({100000, 1})
    ->Args({100000, 2})
    ->Args({1000000, 1})
    ->Args({1000000, 2})
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond)
    ->MinTime(2.0);
BENCHMARK(BM_DrawReadbackEncode)
    ->Args({1000, 4})
    ->Args({100000, 4})
    ->Args({1000000, 4})
    ->Args({100000, 0})
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond)
    ->Iterations(2);

}  // namespace

BENCHMARK_MAIN();
