#include "fmea/env/render.hpp"

#include "fmea/env/metrics.hpp"
#include "fmea/env/scripted.hpp"
#include "fmea/env/world.hpp"
#include "fmea/semantics/json_io.hpp"
#include "fmea/semantics/presets.hpp"

#include <cairo.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>

#include <filesystem>
#include <sstream>

namespace fmea::env {
namespace {

using ::testing::HasSubstr;

std::vector<std::string> lines(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream in(text);
  for (std::string l; std::getline(in, l);) out.push_back(l);
  return out;
}

TEST(RenderAscii, DrawsClassesAgentsTrailsAndLegend) {
  const Map m = map_from_rows({"..1.", "2...", "...."}, 6, {{0, 2}, {1, 2}});
  Scene s = make_scene(m, paper_true_tables());
  s.trails = {{{0, 2}, {0, 1}, {0, 0}}, {{1, 2}}};
  s.alive = {true, false};
  s.covered.assign(12, 0);
  s.covered[3] = 1;  // (3, 0)
  const auto l = lines(render_ascii(s));
  ASSERT_GE(l.size(), 3u + 6u);
  EXPECT_EQ(l[0], "a.1:");
  EXPECT_EQ(l[1], "2...");  // agent 0 crossed the class-2 cell: it stays visible
  EXPECT_EQ(l[2], "+#..");  // its start cell, not covered here, and agent 1 aborted
  EXPECT_THAT(l[3], HasSubstr("1 slippery_terrain  w="));
  EXPECT_THAT(l[8], HasSubstr("6 low_battery"));
}

TEST(RenderAscii, HazardsStayVisibleUnderTrails) {
  const Map m = map_from_rows({"..1.", "....", "...."}, 6, {{0, 2}});
  Scene s = make_scene(m, paper_true_tables());
  s.trails = {{{0, 2}, {1, 2}, {1, 1}, {2, 1}, {2, 0}, {3, 0}}};
  const auto l = lines(render_ascii(s));
  EXPECT_EQ(l[0], "..1a");
  EXPECT_EQ(l[1], ".++.");
  EXPECT_EQ(l[2], "++..");
  s.covered.assign(12, 1);
  EXPECT_EQ(lines(render_ascii(s))[1], "::::");  // credited cells are not trail marks
  EXPECT_THAT(l[3], HasSubstr("1 slippery_terrain  w="));
}

TEST(RenderImage, WritesPngSvgAndPdf) {
  EnvConfig c;
  CoverageWorld world(c);
  world.reset(0);
  GreedyCoverage policy(c);
  TrailRecorder trails;
  trails.record(world);
  std::vector<int> actions(5);
  for (int t = 0; t < 30; ++t) {
    policy.act(world, actions);
    world.step(actions);
    trails.record(world);
  }
  Scene s = make_scene(world);
  s.trails = trails.trails();
  s.title = "test";
  const auto dir = std::filesystem::temp_directory_path();
  RenderOptions o;
  o.cell_size = 20;
  const auto png = (dir / "fmea_render_test.png").string();
  render_image(s, png, o);
  const std::string bytes = semantics::read_file(png);
  ASSERT_GT(bytes.size(), 1000u);
  EXPECT_EQ(bytes.substr(1, 3), "PNG");
  // IHDR width and height, big-endian at offsets 16 and 20.
  auto be32 = [&](std::size_t at) {
    return (static_cast<unsigned char>(bytes[at]) << 24) |
           (static_cast<unsigned char>(bytes[at + 1]) << 16) |
           (static_cast<unsigned char>(bytes[at + 2]) << 8) | static_cast<unsigned char>(bytes[at + 3]);
  };
  EXPECT_EQ(be32(16), 24u + 20 * 20 + 300);
  EXPECT_EQ(be32(20), 24u + 24 + 20 * 20);
  const auto svg = (dir / "fmea_render_test.svg").string();
  render_image(s, svg, o);
  EXPECT_THAT(semantics::read_file(svg), HasSubstr("<svg"));
  const auto pdf = (dir / "fmea_render_test.pdf").string();
  render_image(s, pdf, o);
  EXPECT_EQ(semantics::read_file(pdf).substr(0, 4), "%PDF");
  for (const auto& p : {png, svg, pdf}) std::filesystem::remove(p);
  EXPECT_THROW(render_image(s, (dir / "x.bmp").string(), o), std::invalid_argument);
  EXPECT_THROW(render_image(s, "/no/such/dir/x.png", o), std::runtime_error);
  // Written through write_file_atomic: a folder named like an image is refused and kept, and a
  // replaced image keeps its mode.
  const auto folder = dir / "fmea_render_test_folder.png";
  std::filesystem::create_directories(folder);
  EXPECT_THAT([&] { render_image(s, folder.string(), o); },
              ::testing::ThrowsMessage<std::runtime_error>(HasSubstr("is a directory")));
  EXPECT_TRUE(std::filesystem::is_directory(folder));
  std::filesystem::remove(folder);
  render_image(s, png, o);
  std::filesystem::permissions(png, std::filesystem::perms::owner_read |
                                        std::filesystem::perms::owner_write);
  render_image(s, png, o);
  EXPECT_EQ(std::filesystem::status(png).permissions() & std::filesystem::perms::all,
            std::filesystem::perms::owner_read | std::filesystem::perms::owner_write);
  std::filesystem::remove(png);
}

// render_rgb gives the pixels render_image writes as a PNG (read back through Cairo), for a
// scene with trails, a title and the legend, at two cell sizes.
TEST(RenderRgb, SamePixelsAsThePng) {
  EnvConfig c;
  c.width = 13;
  c.height = 10;
  CoverageWorld world(c);
  world.reset(3);
  GreedyCoverage policy(c);
  TrailRecorder trails;
  trails.record(world);
  std::vector<int> actions(static_cast<std::size_t>(c.num_agents));
  for (int t = 0; t < 12; ++t) {
    policy.act(world, actions);
    world.step(actions);
    trails.record(world);
  }
  Scene s = make_scene(world);
  s.trails = trails.trails();
  s.title = "pixels";
  const auto png = (std::filesystem::temp_directory_path() / "fmea_render_rgb_test.png").string();
  for (const int cell : {9, 28}) {
    RenderOptions o;
    o.cell_size = cell;
    const RgbImage image = render_rgb(s, o);
    render_image(s, png, o);
    cairo_surface_t* read = cairo_image_surface_create_from_png(png.c_str());
    ASSERT_EQ(cairo_surface_status(read), CAIRO_STATUS_SUCCESS);
    const int w = cairo_image_surface_get_width(read), h = cairo_image_surface_get_height(read);
    ASSERT_EQ(image.width, w);
    ASSERT_EQ(image.height, h);
    ASSERT_EQ(image.pixels.size(), static_cast<std::size_t>(w) * h * 3);
    const unsigned char* data = cairo_image_surface_get_data(read);
    const int stride = cairo_image_surface_get_stride(read);
    int differing = 0, non_white = 0;
    for (int y = 0; y < h; ++y) {
      for (int x = 0; x < w; ++x) {
        std::uint32_t word;  // ARGB32, opaque here: 0xFFRRGGBB
        std::memcpy(&word, data + static_cast<std::ptrdiff_t>(y) * stride + 4 * x, 4);
        const std::uint8_t* rgb = &image.pixels[(static_cast<std::size_t>(y) * w + x) * 3];
        differing += rgb[0] != ((word >> 16) & 0xFF) || rgb[1] != ((word >> 8) & 0xFF) ||
                     rgb[2] != (word & 0xFF);
        non_white += rgb[0] != 255 || rgb[1] != 255 || rgb[2] != 255;
      }
    }
    cairo_surface_destroy(read);
    EXPECT_EQ(differing, 0) << "cell size " << cell;
    EXPECT_GT(non_white, w * h / 10) << "a drawing, not a blank page";
  }
  std::filesystem::remove(png);
  RenderOptions bad;
  bad.cell_size = 1;
  EXPECT_THAT([&] { render_rgb(s, bad); },
              ::testing::ThrowsMessage<std::invalid_argument>(
                  HasSubstr("cell_size = 1, expected 2..400 pixels")));
}

TEST(SequentialColor, LightnessFallsInEqualSteps) {
  // Perceptually uniform in lightness: L* falls linearly from 84 to 22, inside sRGB all the way.
  for (int i = 0; i <= 40; ++i) {
    const double t = i / 40.0;
    const Rgb c = sequential_color(t);
    EXPECT_NEAR(lightness(c), 84.0 - 62.0 * t, 0.5) << t;
    for (double v : {c.r, c.g, c.b}) {
      EXPECT_GT(v, 0.0) << t;  // not clipped: the path stays inside the gamut
      EXPECT_LT(v, 1.0) << t;
    }
  }
  EXPECT_NEAR(lightness({1, 1, 1}), 100.0, 1e-4);
  EXPECT_NEAR(lightness({0, 0, 0}), 0.0, 1e-6);
}

TEST(ClassColors, FollowTheWeightsAndTellNearlyEqualOnesApart) {
  // The paper's truth has four classes within 0.31..0.34 of w; each must get its own shade.
  const auto truth = semantics::tables_from_graph(semantics::load_preset("paper-true"));
  const std::vector<double> w = class_risk_weights(truth);
  const int k = static_cast<int>(w.size()) - 1;
  const std::vector<Rgb> colors = class_colors(w, k);
  ASSERT_EQ(colors.size(), w.size());
  for (int a = 1; a <= k; ++a) {
    for (int b = 1; b <= k; ++b) {
      if (w[a] < w[b]) {
        EXPECT_GT(lightness(colors[a]), lightness(colors[b])) << a << " vs " << b;
      }
      // At least 0.75 of one rank step apart: 46.5 / (K - 1) in L*.
      if (a != b) {
        EXPECT_GT(std::abs(lightness(colors[a]) - lightness(colors[b])), 46.0 / (k - 1));
      }
    }
  }
  // No weights: classes evenly spaced from light to dark.
  const std::vector<Rgb> even = class_colors({}, 3);
  EXPECT_NEAR(lightness(even[1]), 84.0, 0.5);
  EXPECT_NEAR(lightness(even[2]), 53.0, 0.5);
  EXPECT_NEAR(lightness(even[3]), 22.0, 0.5);
}

}  // namespace
}  // namespace fmea::env
