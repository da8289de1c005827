#include "fmea/env/render.hpp"

#include "fmea/env/metrics.hpp"
#include "fmea/env/world.hpp"
#include "fmea/semantics/json_io.hpp"

#include <cairo-pdf.h>
#include <cairo-svg.h>
#include <cairo.h>

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <memory>
#include <sstream>
#include <stdexcept>

namespace fmea::env {

namespace {

constexpr Rgb kPink{0.96, 0.62, 0.74};
constexpr Rgb kBrown{0.55, 0.33, 0.17};
constexpr Rgb kBlack{0.07, 0.07, 0.07};
constexpr Rgb kSafe{0.97, 0.97, 0.95};
constexpr Rgb kCovered{0.80, 0.89, 0.80};
constexpr Rgb kAgentColors[] = {{0.12, 0.47, 0.71}, {1.00, 0.50, 0.05}, {0.17, 0.63, 0.17},
                                {0.84, 0.15, 0.16}, {0.58, 0.40, 0.74}, {0.09, 0.75, 0.81},
                                {0.74, 0.74, 0.13}, {0.89, 0.47, 0.76}, {0.50, 0.50, 0.50},
                                {0.55, 0.34, 0.29}};
constexpr int kNumAgentColors = sizeof(kAgentColors) / sizeof(kAgentColors[0]);

Rgb mix(Rgb a, Rgb b, double t) {
  return {a.r + (b.r - a.r) * t, a.g + (b.g - a.g) * t, a.b + (b.b - a.b) * t};
}

struct WeightRange {
  double lo = 0.0, hi = 1.0;
};

WeightRange weight_range(const Scene& s) {
  WeightRange r;
  if (s.class_weights.size() < 2) return r;
  r.lo = *std::min_element(s.class_weights.begin() + 1, s.class_weights.end());
  r.hi = *std::max_element(s.class_weights.begin() + 1, s.class_weights.end());
  return r;
}

// The weight of a class, or an evenly spaced stand-in when no weights were given.
double class_weight(const Scene& s, int k) {
  if (static_cast<int>(s.class_weights.size()) > k) return s.class_weights[static_cast<std::size_t>(k)];
  return s.map.num_causes > 1 ? static_cast<double>(k - 1) / (s.map.num_causes - 1) : 0.5;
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

void draw(cairo_t* cr, const Scene& s, const RenderOptions& o, double title_h) {
  const double cs = o.cell_size, m = 12.0;
  const double gx = m, gy = m + title_h;
  const WeightRange wr = weight_range(s);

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
      Rgb c = k == 0 ? (is_covered(s, x, y) ? kCovered : kSafe)
                     : hazard_color(class_weight(s, k), wr.lo, wr.hi);
      set(cr, c);
      cairo_rectangle(cr, gx + x * cs, gy + y * cs, cs, cs);
      cairo_fill(cr);
    }
  }
  if (o.grid_lines) {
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
  // Start cells: a dashed outline.
  const double dash[] = {3.0, 2.0};
  cairo_set_dash(cr, dash, 2, 0.0);
  cairo_set_line_width(cr, 1.4);
  set(cr, {0.15, 0.25, 0.55});
  for (const Cell& c : s.map.start_cells) {
    cairo_rectangle(cr, gx + c.x * cs + 2, gy + c.y * cs + 2, cs - 4, cs - 4);
  }
  cairo_stroke(cr);
  cairo_set_dash(cr, nullptr, 0, 0.0);
  // Border.
  cairo_set_line_width(cr, 1.5);
  set(cr, {0.3, 0.3, 0.3});
  cairo_rectangle(cr, gx, gy, s.map.width * cs, s.map.height * cs);
  cairo_stroke(cr);

  auto centre = [&](Cell c) { return std::pair{gx + (c.x + 0.5) * cs, gy + (c.y + 0.5) * cs}; };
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
  cairo_set_font_size(cr, std::max(7.0, cs * 0.42));
  for (std::size_t i = 0; i < s.trails.size(); ++i) {
    if (s.trails[i].empty()) continue;
    auto [x, y] = centre(s.trails[i].back());
    const Rgb c = kAgentColors[i % kNumAgentColors];
    cairo_new_path(cr);  // show_text leaves a current point; do not join it to the next disc
    if (alive(s, i)) {
      cairo_arc(cr, x, y, cs * 0.34, 0.0, 6.283185307179586);
      set(cr, c);
      cairo_fill_preserve(cr);
      cairo_set_line_width(cr, 1.5);
      set(cr, {1, 1, 1});
      cairo_stroke(cr);
      const std::string label = std::to_string(i);
      cairo_text_extents_t ext;
      cairo_text_extents(cr, label.c_str(), &ext);
      cairo_move_to(cr, x - ext.width / 2 - ext.x_bearing, y - ext.height / 2 - ext.y_bearing);
      cairo_show_text(cr, label.c_str());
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

  if (o.legend) {
    const double lx = gx + s.map.width * cs + 16.0;
    double ly = gy + 4.0;
    cairo_set_font_size(cr, 12.0);
    set(cr, kBlack);
    cairo_move_to(cr, lx, ly + 11.0);
    cairo_show_text(cr, "hazard (w = expected severity)");
    ly += 22.0;
    for (int k = 1; k <= s.map.num_causes; ++k) {
      set(cr, hazard_color(class_weight(s, k), wr.lo, wr.hi));
      cairo_rectangle(cr, lx, ly, 14.0, 14.0);
      cairo_fill(cr);
      set(cr, kBlack);
      std::ostringstream label;
      label << class_char(k) << "  " << class_name(s, k);
      if (static_cast<int>(s.class_weights.size()) > k) {
        label.precision(3);
        label << "  w=" << std::fixed << s.class_weights[static_cast<std::size_t>(k)];
      }
      cairo_move_to(cr, lx + 20.0, ly + 11.5);
      cairo_show_text(cr, label.str().c_str());
      ly += 20.0;
    }
    ly += 6.0;
    set(cr, kSafe);
    cairo_rectangle(cr, lx, ly, 14.0, 14.0);
    cairo_fill_preserve(cr);
    set(cr, {0.6, 0.6, 0.6});
    cairo_set_line_width(cr, 0.8);
    cairo_stroke(cr);
    set(cr, kBlack);
    cairo_move_to(cr, lx + 20.0, ly + 11.5);
    cairo_show_text(cr, "safe");
    ly += 20.0;
    set(cr, kCovered);
    cairo_rectangle(cr, lx, ly, 14.0, 14.0);
    cairo_fill(cr);
    set(cr, kBlack);
    cairo_move_to(cr, lx + 20.0, ly + 11.5);
    cairo_show_text(cr, "covered");
  }
}

}  // namespace

Rgb hazard_color(double weight, double min_weight, double max_weight) {
  double t = max_weight > min_weight ? (weight - min_weight) / (max_weight - min_weight) : 0.5;
  t = std::clamp(t, 0.0, 1.0);
  return t < 0.5 ? mix(kPink, kBrown, t / 0.5) : mix(kBrown, kBlack, (t - 0.5) / 0.5);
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
  page.title_h = scene.title.empty() ? 0.0 : 24.0;
  const double legend_w = options.legend ? 300.0 : 0.0;
  const double legend_h = options.legend ? 22.0 + 20.0 * scene.map.num_causes + 52.0 : 0.0;
  double title_w = 0.0;
  if (!scene.title.empty()) {  // measure the title so that it is never cut off
    std::unique_ptr<cairo_surface_t, SurfaceDeleter> scratch(
        cairo_image_surface_create(CAIRO_FORMAT_ARGB32, 1, 1));
    std::unique_ptr<cairo_t, ContextDeleter> cr(cairo_create(scratch.get()));
    cairo_select_font_face(cr.get(), "sans-serif", CAIRO_FONT_SLANT_NORMAL,
                           CAIRO_FONT_WEIGHT_NORMAL);
    cairo_set_font_size(cr.get(), 15.0);
    cairo_text_extents_t ext;
    cairo_text_extents(cr.get(), scene.title.c_str(), &ext);
    title_w = ext.x_advance + 24.0;
  }
  page.width = static_cast<int>(
      std::max(24.0 + scene.map.width * options.cell_size + legend_w, title_w));
  page.height = static_cast<int>(
      24.0 + page.title_h + std::max<double>(scene.map.height * options.cell_size, legend_h));
  return page;
}

}  // namespace

void render_image(const Scene& scene, const std::string& path, const RenderOptions& options) {
  const Page page = page_of(scene, options);
  // Unlike data files, an image is not given folders it lacks (a typo in --out stays an error).
  const std::filesystem::path parent = std::filesystem::path(path).parent_path();
  if (!parent.empty() && !std::filesystem::is_directory(parent)) {
    throw std::runtime_error("render: cannot write '" + path + "': folder '" + parent.string() +
                             "' does not exist");
  }
  try {
    write_drawing(path, page.width, page.height,
                  [&](cairo_t* cr) { draw(cr, scene, options, page.title_h); });
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(std::string("render: ") + e.what());
  } catch (const std::runtime_error& e) {
    throw std::runtime_error(std::string("render: ") + e.what());
  }
}

RgbImage render_rgb(const Scene& scene, const RenderOptions& options) {
  const Page page = page_of(scene, options);
  std::unique_ptr<cairo_surface_t, SurfaceDeleter> surface(
      cairo_image_surface_create(CAIRO_FORMAT_RGB24, page.width, page.height));
  if (cairo_surface_status(surface.get()) != CAIRO_STATUS_SUCCESS) {
    throw std::runtime_error(std::string("render: cannot create a ") +
                             std::to_string(page.width) + " x " + std::to_string(page.height) +
                             " picture: " +
                             cairo_status_to_string(cairo_surface_status(surface.get())));
  }
  paint_page(surface.get(), [&](cairo_t* cr) { draw(cr, scene, options, page.title_h); },
             "render: drawing failed: ");
  cairo_surface_flush(surface.get());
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

void write_drawing(const std::string& path, int width, int height,
                   const std::function<void(cairo_t*)>& draw) {
  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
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
  const WeightRange wr = weight_range(s);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const std::size_t i = static_cast<std::size_t>(y) * w + x;
      const int k = s.map.at(x, y);
      pic[i] = k == 0 ? (is_covered(s, x, y) ? ':' : '.') : class_char(k);
      if (k != 0) {
        const double t = wr.hi > wr.lo ? (class_weight(s, k) - wr.lo) / (wr.hi - wr.lo) : 0.5;
        shade[i] = t < 1.0 / 3 ? 218 : t < 2.0 / 3 ? 130 : 236;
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
        out << "\x1b[48;5;" << shade[i] << "m" << (shade[i] == 236 ? "\x1b[97m" : "\x1b[30m")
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
