#include "fmea/env/recording.hpp"

#include "fmea/env/render.hpp"
#include "fmea/env/scripted.hpp"
#include "fmea/env/world.hpp"
#include "fmea/semantics/json_io.hpp"

#include <gif_lib.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <boost/archive/iterators/binary_from_base64.hpp>
#include <boost/archive/iterators/transform_width.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

namespace fmea::env {
namespace {

using ::testing::HasSubstr;

// A random team on the default world (20 x 20, the paper's truth) for `steps` steps: enough
// hazard entries for several failures.
EpisodeRecording random_episode(int steps, std::uint64_t seed, int* failures_in_stats) {
  EnvConfig c;
  c.t_max = steps;
  CoverageWorld world(c);
  EpisodeRecorder recorder("random team");
  world.reset(seed);
  recorder.record(world);
  RandomPolicy policy(seed + 1);
  std::vector<int> actions(static_cast<std::size_t>(c.num_agents));
  while (!world.done()) {
    policy.act(actions);
    world.step(actions);
    recorder.record(world);
  }
  *failures_in_stats = world.stats().failures;
  return recorder.recording();
}

TEST(EpisodeRecorder, KeepsEveryStepAndEveryFailure) {
  int failures = 0;
  const EpisodeRecording r = random_episode(60, 3, &failures);
  ASSERT_EQ(r.frames.size(), 61u);
  EXPECT_EQ(r.title, "random team");
  int recorded = 0, entries = 0;
  for (std::size_t i = 0; i < r.frames.size(); ++i) {
    const EpisodeFrame& f = r.frames[i];
    EXPECT_EQ(f.t, static_cast<int>(i));
    EXPECT_EQ(f.positions.size(), 5u);
    EXPECT_EQ(f.covered.size(), 400u);
    for (const RecordedFailure& failure : f.failures) {
      ++recorded;
      // Where the agent stood after the step, a hazard of the failure's cause.
      EXPECT_EQ(r.map.at(failure.cell), failure.cause + 1) << "t = " << f.t;
      EXPECT_EQ(f.positions[static_cast<std::size_t>(failure.agent)], failure.cell);
    }
    if (i > 0) {
      EXPECT_GE(f.safe_coverage, r.frames[i - 1].safe_coverage);
      for (const RecordedEntry& entry : f.entries) {
        ++entries;
        EXPECT_EQ(r.map.at(entry.cell), entry.cause + 1);
        EXPECT_NE(r.map.at(r.frames[i - 1].positions[static_cast<std::size_t>(entry.agent)]),
                  entry.cause + 1);
      }
    }
  }
  ASSERT_GT(failures, 0) << "the episode must have failures for this test to mean anything";
  EXPECT_EQ(recorded, failures);
  EXPECT_GT(entries, 0);
  EXPECT_EQ(r.cause_ids.size(), 6u);
  EXPECT_EQ(r.class_weights.size(), 7u);

  // A second reset starts a new recording.
  EnvConfig c;
  CoverageWorld world(c);
  EpisodeRecorder recorder;
  world.reset(1);
  recorder.record(world);
  world.reset(2);
  recorder.record(world);
  EXPECT_EQ(recorder.recording().frames.size(), 1u);
}

TEST(FrameScene, TrailsFailuresAndCaptionUpToTheFrame) {
  int failures = 0;
  const EpisodeRecording r = random_episode(60, 3, &failures);
  std::size_t with_failure = 0;
  while (with_failure < r.frames.size() && r.frames[with_failure].failures.empty()) {
    ++with_failure;
  }
  ASSERT_LT(with_failure, r.frames.size());
  const Scene s = frame_scene(r, with_failure, 3);
  ASSERT_EQ(s.trails.size(), 5u);
  for (const auto& trail : s.trails) EXPECT_EQ(trail.size(), with_failure + 1);
  EXPECT_EQ(s.failure_cells.size(), r.frames[with_failure].failures.size());
  ASSERT_EQ(s.caption.size(), 3u);
  // The step's entries come first, then its failures.
  const EpisodeFrame& f = r.frames[with_failure];
  const std::size_t failure_line = f.entries.size();
  if (failure_line < 3) {
    EXPECT_EQ(s.caption[failure_line], describe(r, f.failures[0]));
    EXPECT_THAT(s.caption[failure_line],
                ::testing::MatchesRegex(
                    "agent [0-4] at \\([0-9]+, [0-9]+\\): [a-z_]+ -> [a-z_]+ -> "
                    "[a-z_]+ \\(severity [0-9.]+, [a-z_]+\\)"));
  }
  for (std::size_t i = 0; i < std::min<std::size_t>(f.entries.size(), 2); ++i) {
    EXPECT_THAT(s.caption[i], ::testing::MatchesRegex(
                                  "agent [0-4] entered [a-z_]+ at \\([0-9]+, [0-9]+\\)"));
  }
  EXPECT_THAT(s.title, HasSubstr("random team, t = " + std::to_string(with_failure) + "/60"));
  const Scene first = frame_scene(r, 0, 3);
  EXPECT_EQ(first.caption[0], "no hazard entered in this step");
  EXPECT_EQ(first.caption[1], "");
  EXPECT_TRUE(first.failure_cells.empty());
  // More failures than lines: the last line counts the rest.
  EpisodeRecording crowded = r;
  crowded.frames[1].entries.clear();
  crowded.frames[1].failures.assign(5, r.frames[with_failure].failures[0]);
  const Scene c = frame_scene(crowded, 1, 2);
  ASSERT_EQ(c.caption.size(), 2u);
  EXPECT_EQ(c.caption[1], "... and 4 more");
  EXPECT_THROW(frame_scene(r, r.frames.size()), std::out_of_range);
}

struct GifDeleter {
  void operator()(GifFileType* g) const {
    int error = 0;
    DGifCloseFile(g, &error);
  }
};

// The GIF read back with giflib and composed frame by frame (disposal "do not dispose") matches
// every frame render_rgb draws, within the shared palette's error.
TEST(WriteAnimation, GifFramesAreTheRenderedFrames) {
  int failures = 0;
  const EpisodeRecording r = random_episode(12, 5, &failures);
  const auto path = (std::filesystem::temp_directory_path() / "fmea_recording_test.gif").string();
  AnimationOptions o;
  o.render.cell_size = 12;
  o.fps = 5;
  write_animation(r, path, o);
  int error = 0;
  std::unique_ptr<GifFileType, GifDeleter> gif(DGifOpenFileName(path.c_str(), &error));
  ASSERT_TRUE(gif) << GifErrorString(error);
  ASSERT_EQ(DGifSlurp(gif.get()), GIF_OK);
  ASSERT_EQ(gif->ImageCount, static_cast<int>(r.frames.size()));
  const int w = gif->SWidth, h = gif->SHeight;
  std::vector<int> canvas(static_cast<std::size_t>(w) * h, -1);
  const ColorMapObject* palette = gif->SColorMap;
  ASSERT_NE(palette, nullptr);
  RenderOptions render = o.render;
  render.min_width = w, render.min_height = h;
  for (int i = 0; i < gif->ImageCount; ++i) {
    const SavedImage& image = gif->SavedImages[i];
    GraphicsControlBlock gcb;
    ASSERT_EQ(DGifSavedExtensionToGCB(gif.get(), i, &gcb), GIF_OK);
    EXPECT_EQ(gcb.DelayTime, i + 1 == gif->ImageCount ? 200 : 20);
    const GifImageDesc& d = image.ImageDesc;
    for (int y = 0; y < d.Height; ++y) {
      for (int x = 0; x < d.Width; ++x) {
        canvas[static_cast<std::size_t>(d.Top + y) * w + d.Left + x] =
            image.RasterBits[static_cast<std::size_t>(y) * d.Width + x];
      }
    }
    const RgbImage want = render_rgb(frame_scene(r, static_cast<std::size_t>(i), 3), render);
    ASSERT_EQ(want.width, w);
    ASSERT_EQ(want.height, h);
    double error_sum = 0.0;
    for (std::size_t p = 0; p < canvas.size(); ++p) {
      ASSERT_GE(canvas[p], 0) << "pixel " << p << " never drawn";
      const GifColorType c = palette->Colors[canvas[p]];
      error_sum += std::abs(c.Red - want.pixels[3 * p]) +
                   std::abs(c.Green - want.pixels[3 * p + 1]) +
                   std::abs(c.Blue - want.pixels[3 * p + 2]);
    }
    EXPECT_LT(error_sum / (3.0 * canvas.size()), 1.0) << "frame " << i;
    // Later frames hold only what changed, so the file stays small.
    if (i > 0) {
      EXPECT_LT(d.Width * d.Height, w * h) << "frame " << i;
    }
  }
  std::filesystem::remove(path);
}

std::string from_base64(std::string text) {
  using namespace boost::archive::iterators;
  using Decoder = transform_width<binary_from_base64<std::string::const_iterator>, 8, 6>;
  const auto padding = text.size() - text.find_last_not_of('=') - 1;
  std::replace(text.end() - static_cast<std::ptrdiff_t>(padding), text.end(), '=', 'A');
  std::string out(Decoder(text.begin()), Decoder(text.end()));
  out.resize(out.size() - padding);
  return out;
}

TEST(WriteAnimation, HtmlPageHoldsEveryFrameAsPngAndTheFailures) {
  int failures = 0;
  EpisodeRecording r = random_episode(10, 5, &failures);
  r.title = "a </script> & <b>title</b>";
  const auto path = (std::filesystem::temp_directory_path() / "fmea_recording_test.html").string();
  AnimationOptions o;
  o.render.cell_size = 10;
  write_animation(r, path, o);
  const std::string page = semantics::read_file(path);
  EXPECT_THAT(page, HasSubstr("<title>a &lt;/script&gt; &amp; &lt;b&gt;title&lt;/b&gt;</title>"));
  EXPECT_EQ(page.find("</script> &"), std::string::npos) << "the title must not end the script";
  EXPECT_THAT(page, HasSubstr("max=\"10\""));
  // The frames: a JSON array of base64 PNGs of the map alone (title and failures are text on the
  // page), the first exactly render_png of frame 0 without legend and title.
  const auto start = page.find("const frames = [\"") + std::string("const frames = [\"").size();
  const auto end = page.find('"', start);
  ASSERT_NE(end, std::string::npos);
  Scene first = frame_scene(r, 0, 0);
  first.title.clear();
  RenderOptions map_only = o.render;
  map_only.legend = false;
  EXPECT_EQ(from_base64(page.substr(start, end - start)), render_png(first, map_only));
  std::size_t pngs = 0;
  for (auto at = page.find("iVBORw0KGgo"); at != std::string::npos;
       at = page.find("iVBORw0KGgo", at + 1)) {
    ++pngs;
  }
  EXPECT_EQ(pngs, r.frames.size() + 1) << "every frame, and the whole episode with the legend";
  EXPECT_THAT(page, HasSubstr("<img id=\"whole\""));
  // One table row per failure.
  std::size_t rows = 0;
  for (auto at = page.find("<tr data-t="); at != std::string::npos;
       at = page.find("<tr data-t=", at + 1)) {
    ++rows;
  }
  EXPECT_EQ(rows, static_cast<std::size_t>(failures));
  std::filesystem::remove(path);
}

TEST(WriteAnimation, RefusesWhatItCannotWrite) {
  int failures = 0;
  const EpisodeRecording r = random_episode(3, 1, &failures);
  const auto dir = std::filesystem::temp_directory_path();
  EXPECT_THAT([&] { write_animation(r, (dir / "x.mp4").string()); },
              ::testing::ThrowsMessage<std::invalid_argument>(
                  HasSubstr("has extension '.mp4', expected .gif or .html")));
  EXPECT_THAT([&] { write_animation(EpisodeRecording{}, (dir / "x.gif").string()); },
              ::testing::ThrowsMessage<std::invalid_argument>(HasSubstr("holds no frame")));
  AnimationOptions slow;
  slow.fps = 0.1;
  EXPECT_THAT([&] { write_animation(r, (dir / "x.gif").string(), slow); },
              ::testing::ThrowsMessage<std::invalid_argument>(
                  HasSubstr("fps = 0.100000, expected 0.5..60")));
  EXPECT_THAT([&] { write_animation(r, "/no/such/folder/x.html"); },
              ::testing::ThrowsMessage<std::runtime_error>(
                  HasSubstr("folder '/no/such/folder' does not exist")));
  EXPECT_FALSE(std::filesystem::exists(dir / "x.gif"));
}

}  // namespace
}  // namespace fmea::env
