// MP4 and PNG outputs: ffprobe sees H.264 yuv420p of the right size and frame count, decoded
// frames match the renderer's own within codec tolerance, PNG frames match exactly, and every
// failure (missing ffmpeg, dying ffmpeg, unwritable path, abort) is one RenderError and no file.
#include <gtest/gtest.h>

#include <unistd.h>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <string>

#include "render/render_error.hpp"
#include "render/video_encoder.hpp"
#include "render/video_recorder.hpp"
#include "tests/test_render_support.hpp"

#define STB_IMAGE_STATIC
#define STB_IMAGE_IMPLEMENTATION
#include <stb/stb_image.h>

namespace shoal {
namespace {

namespace fs = std::filesystem;

// Runs a shell command and returns its stdout.
std::string capture(const std::string& cmd) {
  std::string out;
  FILE* p = popen(cmd.c_str(), "r");
  if (p == nullptr) return out;
  char buf[4096];
  std::size_t n;
  while ((n = fread(buf, 1, sizeof buf, p)) > 0) out.append(buf, n);
  pclose(p);
  return out;
}

class RenderVideo : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { test::forget_display(); }
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("shoal-render-video-" + std::to_string(getpid()) + "-" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    unsetenv(render::kFfmpegEnv);
  }
  void TearDown() override {
    unsetenv(render::kFfmpegEnv);
    fs::remove_all(dir_);
  }
  // A few agents circling with the predator chasing: every frame differs.
  static test::ToyFleet fleet_at(int k) {
    test::ToyFleet f;
    for (int i = 0; i < 12; ++i) {
      const double a = 0.15 * k + i * std::numbers::pi / 6;
      f.add(50 + 30 * std::cos(a), 50 + 30 * std::sin(a), a + std::numbers::pi / 2, static_cast<std::uint8_t>(i % 3));
    }
    f.extra.has_predator = true;
    f.extra.predator_x = 50 + 5.0 * k;
    f.extra.predator_y = 50;
    f.extra.r_p = 8;
    f.extra.has_food = true;
    f.extra.food_x = 90;
    f.extra.food_y = 90;
    f.extra.t = 0.1 * k;
    f.extra.step = k;
    f.extra.counts = {4, 4, 4};
    return f;
  }
  fs::path dir_;
};

TEST_F(RenderVideo, Mp4HasCodecSizeFrameCountAndMatchesTheRenderersFrames) {
  auto p = test::fixed_scene(320, 240);
  p.video.fps = 10;
  p.video.trails = true;
  constexpr int kFrames = 12;
  const fs::path mp4 = dir_ / "out.mp4", frames = dir_ / "frames";
  {
    render::VideoRecorder rec(p, mp4, frames);
    for (int k = 0; k < kFrames; ++k) rec.add_frame(fleet_at(k).view());
    EXPECT_TRUE(fs::exists(render::partial_name(mp4)));
    EXPECT_FALSE(fs::exists(mp4));
    rec.finish();
  }
  ASSERT_TRUE(fs::exists(mp4));
  EXPECT_FALSE(fs::exists(render::partial_name(mp4)));

  const std::string probe = capture(
      "ffprobe -v error -select_streams v:0 -count_frames -show_entries "
      "stream=codec_name,width,height,pix_fmt,nb_read_frames -of csv=p=0 '" +
      mp4.string() + "'");
  EXPECT_EQ(probe, "h264,320,240,yuv420p," + std::to_string(kFrames) + "\n");

  // The renderer's own frames, drawn again by a second renderer with the same options.
  render::Renderer reference(render::render_options(p), p.video);
  std::vector<std::vector<std::uint8_t>> want(kFrames);
  for (int k = 0; k < kFrames; ++k) {
    reference.draw(fleet_at(k).view());
    reference.read_pixels(want[static_cast<std::size_t>(k)]);
  }

  // PNG frames: exactly the renderer's pixels.
  for (int k = 0; k < kFrames; ++k) {
    int w = 0, h = 0, ch = 0;
    const fs::path png = frames / render::PngSequence::frame_name(k);
    unsigned char* img = stbi_load(png.c_str(), &w, &h, &ch, 4);
    ASSERT_NE(img, nullptr) << png;
    ASSERT_EQ(w, 320);
    ASSERT_EQ(h, 240);
    const auto& ref = want[static_cast<std::size_t>(k)];
    EXPECT_TRUE(std::equal(ref.begin(), ref.end(), img)) << "PNG frame " << k;
    stbi_image_free(img);
  }
  EXPECT_FALSE(fs::exists(frames / render::PngSequence::frame_name(kFrames)));

  // Decoded MP4 frames: within codec tolerance of the renderer's (PSNR over RGB).
  const fs::path raw = dir_ / "decoded.rgba";
  ASSERT_EQ(
      std::system(("ffmpeg -v error -i '" + mp4.string() +
                   "' -vf scale=in_color_matrix=bt709:in_range=tv -f rawvideo -pix_fmt rgba -y '" + raw.string() + "'")
                      .c_str()),
      0);
  std::ifstream in(raw, std::ios::binary);
  std::vector<char> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::size_t frame_bytes = 320u * 240u * 4u;
  ASSERT_EQ(bytes.size(), frame_bytes * kFrames);
  for (int k = 0; k < kFrames; ++k) {
    const auto& ref = want[static_cast<std::size_t>(k)];
    double sq = 0;
    for (std::size_t i = 0; i < frame_bytes; ++i) {
      if (i % 4 == 3) continue;
      const double d = static_cast<double>(static_cast<unsigned char>(bytes[k * frame_bytes + i])) - ref[i];
      sq += d * d;
    }
    const double mse = sq / (320.0 * 240.0 * 3.0);
    const double psnr = 10.0 * std::log10(255.0 * 255.0 / std::max(mse, 1e-9));
    EXPECT_GT(psnr, 30.0) << "frame " << k;
  }
  // And decoding is sensitive: frame 0 against frame 6 is far from a match.
  double sq = 0;
  for (std::size_t i = 0; i < frame_bytes; ++i) {
    const double d = static_cast<double>(static_cast<unsigned char>(bytes[i])) - want[6][i];
    sq += d * d;
  }
  EXPECT_LT(10.0 * std::log10(255.0 * 255.0 / (sq / (320.0 * 240.0 * 4.0))), 30.0);
}

TEST_F(RenderVideo, MissingFfmpegIsOneClearErrorAndLeavesNoFile) {
  setenv(render::kFfmpegEnv, "/nonexistent/ffmpeg", 1);
  const fs::path mp4 = dir_ / "out.mp4";
  try {
    render::VideoRecorder rec(test::fixed_scene(), mp4, {});
    FAIL() << "expected RenderError";
  } catch (const render::RenderError& e) {
    EXPECT_NE(std::string(e.what()).find("ffmpeg not found"), std::string::npos) << e.what();
    EXPECT_EQ(std::string(e.what()).find('\n'), std::string::npos);
  }
  EXPECT_TRUE(fs::is_empty(dir_));
}

TEST_F(RenderVideo, FfmpegThatDiesIsOneClearErrorNotACrash) {
  // `false` exits at once without reading: 1280x720 frames overflow the pipe, so the write sees
  // EPIPE (SIGPIPE must not kill us); otherwise finish() sees the exit status.
  setenv(render::kFfmpegEnv, "false", 1);
  const fs::path mp4 = dir_ / "out.mp4";
  auto p = test::fixed_scene(1280, 720);
  try {
    render::VideoRecorder rec(p, mp4, {});
    for (int k = 0; k < 8; ++k) rec.add_frame(fleet_at(k).view());
    rec.finish();
    FAIL() << "expected RenderError";
  } catch (const render::RenderError& e) {
    const std::string what = e.what();
    EXPECT_TRUE(what.find("ffmpeg stopped reading frames") != std::string::npos ||
                what.find("ffmpeg failed (exit status 1)") != std::string::npos)
        << what;
  }
  EXPECT_TRUE(fs::is_empty(dir_));
}

TEST_F(RenderVideo, UnwritablePathIsOneClearError) {
  for (const fs::path& bad : {dir_ / "no" / "such" / "dir" / "out.mp4", dir_}) {
    try {
      render::VideoRecorder rec(test::fixed_scene(), bad, {});
      FAIL() << "expected RenderError for " << bad;
    } catch (const render::RenderError& e) {
      EXPECT_NE(std::string(e.what()).find("cannot write"), std::string::npos) << e.what();
    }
  }
  EXPECT_TRUE(fs::is_empty(dir_));
}

TEST_F(RenderVideo, OddSizeIsRejectedUpFront) {
  EXPECT_THROW(render::VideoRecorder(test::fixed_scene(321, 240), dir_ / "out.mp4", {}), render::RenderError);
  EXPECT_TRUE(fs::is_empty(dir_));
}

TEST_F(RenderVideo, AbortLeavesNothingBehind) {
  const fs::path mp4 = dir_ / "out.mp4", frames = dir_ / "frames";
  {
    render::VideoRecorder rec(test::fixed_scene(), mp4, frames);
    for (int k = 0; k < 3; ++k) rec.add_frame(fleet_at(k).view());
    // destroyed without finish(): an exception unwinding through the run loop
  }
  EXPECT_TRUE(fs::is_empty(dir_));
}

TEST_F(RenderVideo, NonEmptyFramesFolderIsNotOverwritten) {
  fs::create_directories(dir_ / "frames");
  std::ofstream(dir_ / "frames" / "keep.txt") << "earlier results";
  EXPECT_THROW(render::VideoRecorder(test::fixed_scene(), {}, dir_ / "frames"), render::RenderError);
  EXPECT_TRUE(fs::exists(dir_ / "frames" / "keep.txt"));
}

TEST(RenderLinking, NoWindowSystemLibraries) {
  // Linked through glvnd's libEGL and libOpenGL only (the one desktop GL context of gpu/, which
  // the renderer draws in): nothing of X11, XCB, Wayland or GLX.
  const std::string libs = capture("ldd /proc/" + std::to_string(getpid()) + "/exe");
  ASSERT_NE(libs.find("libEGL.so.1"), std::string::npos) << libs;
  EXPECT_NE(libs.find("libOpenGL.so.0"), std::string::npos) << libs;
  for (const char* bad : {"libX11", "libxcb", "libwayland", "libGLX", "libGL.so"})
    EXPECT_EQ(libs.find(bad), std::string::npos) << bad << " in\n" << libs;
}

}  // namespace
}  // namespace shoal
