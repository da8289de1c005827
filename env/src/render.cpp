#include "fmea/env/render.hpp"

#include "fmea/env/metrics.hpp"
#include "fmea/env/world.hpp"
#include "fmea/semantics/json_io.hpp"
#include "image_path.hpp"

#include <cairo-pdf.h>
#include <cairo-svg.h>
#include <cairo.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <memory>
#include <sstream>
#include <stdexcept>

namespace fmea::env {

namespace {

constexpr Rgb kBlack{0.07, 0.07, 0.07};
constexpr Rgb kSafe{0.97, 0.97, 0.95};
constexpr Rgb kCovered{0.80, 0.89, 0.80};
constexpr Rgb kStartOutline{0.15, 0.25, 0.55};
constexpr Rgb kAgentColors[] = {{0.12, 0.47, 0.71}, {1.00, 0.50, 0.05}, {0.17, 0.63, 0.17},
                                {0.84, 0.15, 0.16}, {0.58, 0.40, 0.74}, {0.09, 0.75, 0.81},
                                {0.74, 0.74, 0.13}, {0.89, 0.47, 0.76}, {0.50, 0.50, 0.50},
                                {0.55, 0.34, 0.29}};
constexpr int kNumAgentColors = sizeof(kAgentColors) / sizeof(kAgentColors[0]);
constexpr double kPi = 3.141592653589793;

// sRGB <-> CIE XYZ (D65) <-> CIELAB.
double to_linear(double c) { return c <= 0.04045 ? c / 12.92 : std::pow((c + 0.055) / 1.055, 2.4); }
double from_linear(double c) {
  return c <= 0.0031308 ? 12.92 * c : 1.055 * std::pow(c, 1.0 / 2.4) - 0.055;
}
constexpr double kLabEpsilon = 216.0 / 24389.0, kLabKappa = 24389.0 / 27.0;
constexpr double kWhiteX = 0.95047, kWhiteZ = 1.08883;

Rgb lab_to_rgb(double l, double a, double b) {
  const double fy = (l + 16.0) / 116.0, fx = fy + a / 500.0, fz = fy - b / 200.0;
  auto inverse = [](double f) {
    return f * f * f > kLabEpsilon ? f * f * f : (116.0 * f - 16.0) / kLabKappa;
  };
  const double x = kWhiteX * inverse(fx), y = inverse(fy), z = kWhiteZ * inverse(fz);
  auto channel = [](double v) { return std::clamp(from_linear(v), 0.0, 1.0); };
  return {channel(3.2404542 * x - 1.5371385 * y - 0.4985314 * z),
          channel(-0.9692660 * x + 1.8760108 * y + 0.0415560 * z),
          channel(0.0556434 * x - 0.2040259 * y + 1.0572252 * z)};
}

// Positions t_k of the classes on the sequential map (index 0 unused), as class_colors says.
std::vector<double> class_positions(const std::vector<double>& weights, int num_causes) {
  std::vector<double> w(static_cast<std::size_t>(num_causes) + 1, 0.0);
  for (int k = 1; k <= num_causes; ++k) {
    w[static_cast<std::size_t>(k)] =
        static_cast<int>(weights.size()) > k ? weights[static_cast<std::size_t>(k)] : k;
  }
  std::vector<double> t(w.size(), 0.5);
  if (num_causes < 2) return t;
  const auto lo = *std::min_element(w.begin() + 1, w.end());
  const auto hi = *std::max_element(w.begin() + 1, w.end());
  std::vector<int> order(static_cast<std::size_t>(num_causes));
  for (int k = 1; k <= num_causes; ++k) order[static_cast<std::size_t>(k - 1)] = k;
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
    return w[static_cast<std::size_t>(a)] < w[static_cast<std::size_t>(b)];
  });
  for (int rank = 0; rank < num_causes; ++rank) {
    const auto k = static_cast<std::size_t>(order[static_cast<std::size_t>(rank)]);
    const double u = hi > lo ? (w[k] - lo) / (hi - lo) : 0.5;
    t[k] = 0.25 * u + 0.75 * static_cast<double>(rank) / (num_causes - 1);
  }
  return t;
}

std::string class_name(const Scene& s, int k) {
  if (static_cast<int>(s.cause_ids.size()) >= k) return s.cause_ids[static_cast<std::size_t>(k - 1)];
  return "class " + std::to_string(k);
}

bool is_covered(const Scene& s, int x, int y) {
  return !s.covered.empty() && s.covered[static_cast<std::size_t>(y) * s.map.width + x] != 0;
}

bool alive(const Scene& s, std::size_t agent) {
  return s.alive.empty() || agent >= s.alive.size() || s.alive[agent];
}

// cairo's write callback: appends to the std::string in `closure`.
cairo_status_t append_bytes(void* closure, const unsigned char* data, unsigned int length) {
  static_cast<std::string*>(closure)->append(reinterpret_cast<const char*>(data), length);
  return CAIRO_STATUS_SUCCESS;
}

struct SurfaceDeleter {
  void operator()(cairo_surface_t* s) const { cairo_surface_destroy(s); }
};
struct ContextDeleter {
  void operator()(cairo_t* c) const { cairo_destroy(c); }
};

void set(cairo_t* cr, Rgb c, double alpha = 1.0) { cairo_set_source_rgba(cr, c.r, c.g, c.b, alpha); }

// Geometry shared by the page size (page_of) and the drawing.
constexpr double kMargin = 12.0, kTitleHeight = 24.0, kLegendWidth = 300.0, kLegendRow = 20.0;
constexpr double kCaptionRow = 16.0;
constexpr int kLegendMarks = 7;  // safe, covered, start, agent, trail, aborted, failure

double legend_height(int num_causes) {
  return 22.0 + kLegendRow * num_causes + 6.0 + kLegendRow * kLegendMarks;
}

void show_centred(cairo_t* cr, const std::string& text, double x, double y) {
  cairo_text_extents_t ext;
  cairo_text_extents(cr, text.c_str(), &ext);
  cairo_move_to(cr, x - ext.width / 2 - ext.x_bearing, y - ext.height / 2 - ext.y_bearing);
  cairo_show_text(cr, text.c_str());
}

// The marks, each drawn in a square of side `cs` centred on (x, y); the map and the legend share
// them.
void draw_start_outline(cairo_t* cr, double x, double y, double cs) {
  const double dash[] = {3.0, 2.0};
  cairo_set_dash(cr, dash, 2, 0.0);
  cairo_set_line_width(cr, 1.4);
  set(cr, kStartOutline);
  cairo_rectangle(cr, x - cs / 2 + 2, y - cs / 2 + 2, cs - 4, cs - 4);
  cairo_stroke(cr);
  cairo_set_dash(cr, nullptr, 0, 0.0);
}

void draw_agent(cairo_t* cr, double x, double y, double cs, std::size_t agent, bool is_alive) {
  const Rgb c = kAgentColors[agent % kNumAgentColors];
  cairo_new_path(cr);  // show_text leaves a current point; do not join it to the disc
  if (is_alive) {
    cairo_arc(cr, x, y, cs * 0.34, 0.0, 2 * kPi);
    set(cr, c);
    cairo_fill_preserve(cr);
    cairo_set_line_width(cr, 1.5);
    set(cr, {1, 1, 1});
    cairo_stroke(cr);
    cairo_set_font_size(cr, std::max(7.0, cs * 0.42));
    show_centred(cr, std::to_string(agent), x, y);
  } else {
    const double r = cs * 0.3;
    cairo_set_line_width(cr, std::max(2.0, cs * 0.12));
    set(cr, c);
    cairo_move_to(cr, x - r, y - r);
    cairo_line_to(cr, x + r, y + r);
    cairo_move_to(cr, x + r, y - r);
    cairo_line_to(cr, x - r, y + r);
    cairo_stroke(cr);
  }
}

// A ring that shows on every background: white under black.
void draw_failure_ring(cairo_t* cr, double x, double y, double cs) {
  const double width = std::max(1.5, cs * 0.09);
  cairo_new_path(cr);
  cairo_arc(cr, x, y, cs * 0.44, 0.0, 2 * kPi);
  cairo_set_line_width(cr, width + 2.0);
  set(cr, {1, 1, 1});
  cairo_stroke_preserve(cr);
  cairo_set_line_width(cr, width);
  set(cr, {0, 0, 0});
  cairo_stroke(cr);
}

void draw(cairo_t* cr, const Scene& s, const RenderOptions& o, double title_h) {
  const double cs = o.cell_size, m = kMargin;
  const double gx = m, gy = m + title_h;
  const std::vector<Rgb> colors = class_colors(s.class_weights, s.map.num_causes);

  cairo_select_font_face(cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
  if (!s.title.empty()) {
    cairo_set_font_size(cr, 15.0);
    set(cr, kBlack);
    cairo_move_to(cr, m, m + 14.0);
    cairo_show_text(cr, s.title.c_str());
  }

  for (int y = 0; y < s.map.height; ++y) {
    for (int x = 0; x < s.map.width; ++x) {
      const int k = s.map.at(x, y);
      set(cr, k == 0 ? (is_covered(s, x, y) ? kCovered : kSafe)
                     : colors[static_cast<std::size_t>(k)]);
      cairo_rectangle(cr, gx + x * cs, gy + y * cs, cs, cs);
      cairo_fill(cr);
    }
  }
  // The class on every hazard cell, light on dark colours and dark on light ones.
  if (cs >= 10) {
    cairo_set_font_size(cr, cs * 0.45);
    for (int y = 0; y < s.map.height; ++y) {
      for (int x = 0; x < s.map.width; ++x) {
        const int k = s.map.at(x, y);
        if (k == 0) continue;
        const bool dark = lightness(colors[static_cast<std::size_t>(k)]) < 55.0;
        set(cr, dark ? Rgb{1, 1, 1} : Rgb{0, 0, 0}, 0.55);
        show_centred(cr, std::string(1, class_char(k)), gx + (x + 0.5) * cs, gy + (y + 0.5) * cs);
      }
    }
  }
  if (o.grid_lines) {
    cairo_new_path(cr);
    cairo_set_line_width(cr, 0.6);
    set(cr, {0.75, 0.75, 0.75});
    for (int x = 0; x <= s.map.width; ++x) {
      cairo_move_to(cr, gx + x * cs, gy);
      cairo_line_to(cr, gx + x * cs, gy + s.map.height * cs);
    }
    for (int y = 0; y <= s.map.height; ++y) {
      cairo_move_to(cr, gx, gy + y * cs);
      cairo_line_to(cr, gx + s.map.width * cs, gy + y * cs);
    }
    cairo_stroke(cr);
  }
  auto centre = [&](Cell c) { return std::pair{gx + (c.x + 0.5) * cs, gy + (c.y + 0.5) * cs}; };
  for (const Cell& c : s.map.start_cells) {
    auto [x, y] = centre(c);
    draw_start_outline(cr, x, y, cs);
  }
  // Border.
  cairo_set_line_width(cr, 1.5);
  set(cr, {0.3, 0.3, 0.3});
  cairo_rectangle(cr, gx, gy, s.map.width * cs, s.map.height * cs);
  cairo_stroke(cr);

  for (const Cell& c : s.failure_cells) {
    if (!s.map.inside(c)) continue;
    auto [x, y] = centre(c);
    draw_failure_ring(cr, x, y, cs);
  }
  cairo_set_line_cap(cr, CAIRO_LINE_CAP_ROUND);
  cairo_set_line_join(cr, CAIRO_LINE_JOIN_ROUND);
  for (std::size_t i = 0; i < s.trails.size(); ++i) {
    const auto& trail = s.trails[i];
    if (trail.size() < 2) continue;
    // Offset each agent's line a little so shared corridors stay readable.
    const double off = (static_cast<double>(i % 5) - 2.0) * cs * 0.06;
    set(cr, kAgentColors[i % kNumAgentColors], 0.85);
    cairo_set_line_width(cr, std::max(1.5, cs * 0.14));
    auto [x0, y0] = centre(trail[0]);
    cairo_move_to(cr, x0 + off, y0 + off);
    for (std::size_t t = 1; t < trail.size(); ++t) {
      auto [x, y] = centre(trail[t]);
      cairo_line_to(cr, x + off, y + off);
    }
    cairo_stroke(cr);
  }
  for (std::size_t i = 0; i < s.trails.size(); ++i) {
    if (s.trails[i].empty()) continue;
    auto [x, y] = centre(s.trails[i].back());
    draw_agent(cr, x, y, cs, i, alive(s, i));
  }

  if (!s.caption.empty()) {
    cairo_new_path(cr);
    cairo_set_font_size(cr, 12.0);
    set(cr, kBlack);
    double y = gy + s.map.height * cs + kCaptionRow;
    for (const std::string& line : s.caption) {
      cairo_move_to(cr, gx, y);
      cairo_show_text(cr, line.c_str());
      y += kCaptionRow;
    }
  }

  if (!o.legend) return;
  const double lx = gx + s.map.width * cs + 16.0, sw = 14.0;  // swatch side
  double ly = gy + 4.0;
  cairo_new_path(cr);
  cairo_set_font_size(cr, 12.0);
  set(cr, kBlack);
  cairo_move_to(cr, lx, ly + 11.0);
  cairo_show_text(cr, "hazard class (w = expected severity)");
  ly += 22.0;
  auto label = [&](const std::string& text) {
    cairo_new_path(cr);
    cairo_set_font_size(cr, 12.0);
    set(cr, kBlack);
    cairo_move_to(cr, lx + 22.0, ly + 11.5);
    cairo_show_text(cr, text.c_str());
    ly += kLegendRow;
  };
  const double mx = lx + sw / 2, my_offset = sw / 2;  // a mark's centre in its row
  for (int k = 1; k <= s.map.num_causes; ++k) {
    const Rgb c = colors[static_cast<std::size_t>(k)];
    set(cr, c);
    cairo_rectangle(cr, lx, ly, sw, sw);
    cairo_fill(cr);
    cairo_set_font_size(cr, 10.0);
    set(cr, lightness(c) < 55.0 ? Rgb{1, 1, 1} : Rgb{0, 0, 0});
    show_centred(cr, std::string(1, class_char(k)), mx, ly + my_offset);
    std::ostringstream text;
    text << class_name(s, k);
    if (static_cast<int>(s.class_weights.size()) > k) {
      text.precision(3);
      text << "  w=" << std::fixed << s.class_weights[static_cast<std::size_t>(k)];
    }
    label(text.str());
  }
  ly += 6.0;
  set(cr, kSafe);
  cairo_rectangle(cr, lx, ly, sw, sw);
  cairo_fill_preserve(cr);
  set(cr, {0.6, 0.6, 0.6});
  cairo_set_line_width(cr, 0.8);
  cairo_stroke(cr);
  label("safe cell");
  set(cr, kCovered);
  cairo_rectangle(cr, lx, ly, sw, sw);
  cairo_fill(cr);
  label("covered (credited) safe cell");
  draw_start_outline(cr, mx, ly + my_offset, sw + 4.0);
  label("start cell (dashed)");
  draw_agent(cr, mx, ly + my_offset, sw + 6.0, 0, true);
  label("agent and its number");
  cairo_set_line_width(cr, 3.0);
  set(cr, kAgentColors[0], 0.85);
  cairo_move_to(cr, lx, ly + my_offset);
  cairo_line_to(cr, lx + sw, ly + my_offset);
  cairo_stroke(cr);
  label("its trail");
  draw_agent(cr, mx, ly + my_offset, sw + 2.0, 0, false);
  label("aborted agent (out of the episode)");
  draw_failure_ring(cr, mx, ly + my_offset, sw + 2.0);
  label("a failure happened here");
}

}  // namespace

Rgb sequential_color(double t) {
  t = std::clamp(t, 0.0, 1.0);
  return lab_to_rgb(84.0 - 62.0 * t, 6.0 + 38.0 * std::sin(kPi * t), 48.0 * (1.0 - t) - 32.0 * t);
}

double lightness(Rgb c) {
  const double y = 0.2126729 * to_linear(c.r) + 0.7151522 * to_linear(c.g) +
                   0.0721750 * to_linear(c.b);
  return y > kLabEpsilon ? 116.0 * std::cbrt(y) - 16.0 : kLabKappa * y;
}

std::vector<Rgb> class_colors(const std::vector<double>& weights, int num_causes) {
  const std::vector<double> t = class_positions(weights, num_causes);
  std::vector<Rgb> colors(t.size());
  for (std::size_t k = 1; k < t.size(); ++k) colors[k] = sequential_color(t[k]);
  return colors;
}

Scene make_scene(const Map& map, const semantics::Tables& truth) {
  Scene s;
  s.map = map;
  s.cause_ids = truth.schema.cause_ids;
  s.class_weights = class_risk_weights(truth);
  return s;
}

Scene make_scene(const CoverageWorld& world) {
  Scene s = make_scene(world.map(), world.config().truth);
  const Map& m = world.map();
  s.covered.assign(static_cast<std::size_t>(m.num_cells()), 0);
  for (int y = 0; y < m.height; ++y) {
    for (int x = 0; x < m.width; ++x) s.covered[static_cast<std::size_t>(y) * m.width + x] = world.covered({x, y});
  }
  for (const Cell& p : world.positions()) s.trails.push_back({p});
  for (const AgentInfo& info : world.last().infos) s.alive.push_back(info.alive);
  return s;
}

void TrailRecorder::record(const CoverageWorld& world) {
  const auto positions = world.positions();
  if (trails_.size() != positions.size()) trails_.assign(positions.size(), {});
  for (std::size_t i = 0; i < positions.size(); ++i) trails_[i].push_back(positions[i]);
}

namespace {

// The page of a scene: the map, the legend beside it and the title above, never cutting off the
// title. Throws std::invalid_argument for a cell size outside 2..400.
struct Page {
  int width = 0, height = 0;
  double title_h = 0.0;
};

// A white page on `surface` with `draw` on it; a Cairo error throws std::runtime_error with
// `failure` and Cairo's reason. The one painting step of render_rgb and write_drawing.
void paint_page(cairo_surface_t* surface, const std::function<void(cairo_t*)>& draw,
                const std::string& failure) {
  std::unique_ptr<cairo_t, ContextDeleter> cr(cairo_create(surface));
  cairo_set_source_rgb(cr.get(), 1, 1, 1);
  cairo_paint(cr.get());
  draw(cr.get());
  if (cairo_status(cr.get()) != CAIRO_STATUS_SUCCESS) {
    throw std::runtime_error(failure + cairo_status_to_string(cairo_status(cr.get())));
  }
}

Page page_of(const Scene& scene, const RenderOptions& options) {
  if (options.cell_size < 2 || options.cell_size > 400) {
    throw std::invalid_argument("render: cell_size = " + std::to_string(options.cell_size) +
                                ", expected 2..400 pixels");
  }
  Page page;
  page.title_h = scene.title.empty() ? 0.0 : kTitleHeight;
  const double legend_w = options.legend ? kLegendWidth : 0.0;
  const double legend_h = options.legend ? legend_height(scene.map.num_causes) : 0.0;
  const double caption_h =
      scene.caption.empty() ? 0.0 : kCaptionRow * static_cast<double>(scene.caption.size()) + 6.0;
  // Measure the title and the caption so that they are never cut off.
  double text_w = 0.0;
  if (!scene.title.empty() || !scene.caption.empty()) {
    std::unique_ptr<cairo_surface_t, SurfaceDeleter> scratch(
        cairo_image_surface_create(CAIRO_FORMAT_ARGB32, 1, 1));
    std::unique_ptr<cairo_t, ContextDeleter> cr(cairo_create(scratch.get()));
    cairo_select_font_face(cr.get(), "sans-serif", CAIRO_FONT_SLANT_NORMAL,
                           CAIRO_FONT_WEIGHT_NORMAL);
    auto measure = [&](const std::string& text, double size) {
      cairo_set_font_size(cr.get(), size);
      cairo_text_extents_t ext;
      cairo_text_extents(cr.get(), text.c_str(), &ext);
      text_w = std::max(text_w, ext.x_advance + 2 * kMargin);
    };
    if (!scene.title.empty()) measure(scene.title, 15.0);
    for (const std::string& line : scene.caption) measure(line, 12.0);
  }
  page.width = std::max(options.min_width,
                        static_cast<int>(std::max(
                            2 * kMargin + scene.map.width * options.cell_size + legend_w, text_w)));
  page.height = std::max(
      options.min_height,
      static_cast<int>(2 * kMargin + page.title_h +
                       std::max<double>(scene.map.height * options.cell_size + caption_h,
                                        legend_h)));
  return page;
}

}  // namespace

PageSize page_size(const Scene& scene, const RenderOptions& options) {
  const Page page = page_of(scene, options);
  return {page.width, page.height};
}

void render_image(const Scene& scene, const std::string& path, const RenderOptions& options) {
  const Page page = page_of(scene, options);
  internal::require_existing_folder(path, "render: ");
  try {
    write_drawing(path, page.width, page.height,
                  [&](cairo_t* cr) { draw(cr, scene, options, page.title_h); });
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(std::string("render: ") + e.what());
  } catch (const std::runtime_error& e) {
    throw std::runtime_error(std::string("render: ") + e.what());
  }
}

namespace {

// The scene drawn on an image surface of `format` the page's size.
std::unique_ptr<cairo_surface_t, SurfaceDeleter> painted_image(const Scene& scene,
                                                               const RenderOptions& options,
                                                               cairo_format_t format, Page* page) {
  *page = page_of(scene, options);
  std::unique_ptr<cairo_surface_t, SurfaceDeleter> surface(
      cairo_image_surface_create(format, page->width, page->height));
  if (cairo_surface_status(surface.get()) != CAIRO_STATUS_SUCCESS) {
    throw std::runtime_error(std::string("render: cannot create a ") +
                             std::to_string(page->width) + " x " + std::to_string(page->height) +
                             " picture: " +
                             cairo_status_to_string(cairo_surface_status(surface.get())));
  }
  paint_page(surface.get(),
             [&](cairo_t* cr) { draw(cr, scene, options, page->title_h); },
             "render: drawing failed: ");
  cairo_surface_flush(surface.get());
  return surface;
}

}  // namespace

RgbImage render_rgb(const Scene& scene, const RenderOptions& options) {
  Page page;
  const auto surface = painted_image(scene, options, CAIRO_FORMAT_RGB24, &page);
  // RGB24 keeps each pixel in a native-endian 32-bit word 0x00RRGGBB, rows `stride` bytes apart.
  RgbImage image;
  image.width = page.width;
  image.height = page.height;
  image.pixels.resize(static_cast<std::size_t>(page.width) * page.height * 3);
  const unsigned char* data = cairo_image_surface_get_data(surface.get());
  const int stride = cairo_image_surface_get_stride(surface.get());
  std::uint8_t* out = image.pixels.data();
  for (int y = 0; y < page.height; ++y) {
    const unsigned char* row = data + static_cast<std::ptrdiff_t>(y) * stride;
    for (int x = 0; x < page.width; ++x) {
      std::uint32_t word;
      std::memcpy(&word, row + 4 * static_cast<std::ptrdiff_t>(x), sizeof word);
      *out++ = static_cast<std::uint8_t>(word >> 16);
      *out++ = static_cast<std::uint8_t>(word >> 8);
      *out++ = static_cast<std::uint8_t>(word);
    }
  }
  return image;
}

std::string render_png(const Scene& scene, const RenderOptions& options) {
  Page page;
  const auto surface = painted_image(scene, options, CAIRO_FORMAT_ARGB32, &page);
  std::string bytes;
  const cairo_status_t status =
      cairo_surface_write_to_png_stream(surface.get(), append_bytes, &bytes);
  if (status != CAIRO_STATUS_SUCCESS) {
    throw std::runtime_error(std::string("render: cannot encode a PNG: ") +
                             cairo_status_to_string(status));
  }
  return bytes;
}

void write_drawing(const std::string& path, int width, int height,
                   const std::function<void(cairo_t*)>& draw) {
  const std::string ext = internal::lowercase_extension(path);
  if (width < 1 || height < 1 || width > 32767 || height > 32767) {  // Cairo's largest
    throw std::invalid_argument("'" + path + "': a " + std::to_string(width) + " x " +
                                std::to_string(height) + " picture, expected 1..32767 each way");
  }
  std::string bytes;
  std::unique_ptr<cairo_surface_t, SurfaceDeleter> surface;
  if (ext == ".png") {
    surface.reset(cairo_image_surface_create(CAIRO_FORMAT_ARGB32, width, height));
  } else if (ext == ".svg") {
    surface.reset(cairo_svg_surface_create_for_stream(append_bytes, &bytes, width, height));
  } else if (ext == ".pdf") {
    surface.reset(cairo_pdf_surface_create_for_stream(append_bytes, &bytes, width, height));
  } else {
    throw std::invalid_argument("'" + path + "' has extension '" + ext +
                                "', expected .png, .svg or .pdf");
  }
  if (cairo_surface_status(surface.get()) != CAIRO_STATUS_SUCCESS) {
    throw std::runtime_error("cannot create '" + path + "': " +
                             cairo_status_to_string(cairo_surface_status(surface.get())));
  }
  paint_page(surface.get(), draw, "drawing '" + path + "' failed: ");
  cairo_status_t status = CAIRO_STATUS_SUCCESS;
  if (ext == ".png") {
    status = cairo_surface_write_to_png_stream(surface.get(), append_bytes, &bytes);
  } else {
    cairo_surface_finish(surface.get());
    status = cairo_surface_status(surface.get());
  }
  if (status != CAIRO_STATUS_SUCCESS) {
    throw std::runtime_error("cannot encode '" + path + "': " + cairo_status_to_string(status));
  }
  semantics::write_file_atomic(path, bytes);
}

std::string render_ascii(const Scene& s, bool color) {
  const int w = s.map.width, h = s.map.height;
  std::vector<char> pic(static_cast<std::size_t>(w) * h);
  std::vector<int> shade(pic.size(), -1);  // ANSI 256-colour background per hazard cell
  const std::vector<double> t = class_positions(s.class_weights, s.map.num_causes);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const std::size_t i = static_cast<std::size_t>(y) * w + x;
      const int k = s.map.at(x, y);
      pic[i] = k == 0 ? (is_covered(s, x, y) ? ':' : '.') : class_char(k);
      if (k != 0) {
        const double tk = t[static_cast<std::size_t>(k)];
        shade[i] = tk < 1.0 / 3 ? 222 : tk < 2.0 / 3 ? 167 : 54;
      }
    }
  }
  // Trails show where an agent went without credit (coverage loss, or no coverage given).
  for (const auto& trail : s.trails) {
    for (std::size_t t = 0; t + 1 < trail.size(); ++t) {
      const Cell c = trail[t];
      if (s.map.inside(c) && s.map.at(c) == 0 && !is_covered(s, c.x, c.y)) {
        pic[static_cast<std::size_t>(c.y) * w + c.x] = '+';
      }
    }
  }
  for (std::size_t a = s.trails.size(); a-- > 0;) {
    if (s.trails[a].empty()) continue;
    const Cell c = s.trails[a].back();
    if (!s.map.inside(c)) continue;
    const char id = a < 26 ? static_cast<char>('a' + a) : '*';
    pic[static_cast<std::size_t>(c.y) * w + c.x] = alive(s, a) ? id : '#';
  }
  std::ostringstream out;
  if (!s.title.empty()) out << s.title << "\n";
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const std::size_t i = static_cast<std::size_t>(y) * w + x;
      if (color && shade[i] >= 0) {
        out << "\x1b[48;5;" << shade[i] << "m" << (shade[i] == 54 ? "\x1b[97m" : "\x1b[30m")
            << pic[i] << "\x1b[0m";
      } else {
        out << pic[i];
      }
    }
    out << "\n";
  }
  for (int k = 1; k <= s.map.num_causes; ++k) {
    out << "  " << class_char(k) << " " << class_name(s, k);
    if (static_cast<int>(s.class_weights.size()) > k) {
      char buf[32];
      std::snprintf(buf, sizeof buf, "  w=%.3f", s.class_weights[static_cast<std::size_t>(k)]);
      out << buf;
    }
    out << "\n";
  }
  out << "  . safe  : covered  + visited, not credited  a-z agents  # aborted\n";
  return out.str();
}

}  // namespace fmea::env
