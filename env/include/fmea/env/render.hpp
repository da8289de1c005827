// Drawing maps, agents and their trails: PNG / SVG / PDF through Cairo (Fig. 1 of the paper) and
// ASCII for the terminal.
//
// Hazards are coloured by the risk weight w_k of their class (expected severity of the cause under
// the given tables) on a perceptually uniform sequential map, light sand (lowest) through red to
// dark plum (highest), and carry their class number ('1'..'9', 'A'..) on every cell, so that two
// classes of nearly equal w still tell apart (class_colors). Safe cells are light, credited
// (covered) safe cells green; start cells have a dashed outline; each agent has its own colour,
// its trail is a line through the cells it occupied and its current cell a numbered disc (a cross
// once it aborted); a cell where a failure happened is ringed. The legend explains every mark.
#pragma once

#include "fmea/env/map.hpp"
#include "fmea/semantics/tables.hpp"

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

struct _cairo;  // cairo_t, for write_drawing's callers (cairo.h)

namespace fmea::env {

class CoverageWorld;

struct Scene {
  Map map;
  // Names (schema.cause_ids) and risk weights (class_risk_weights) of the classes, for colours
  // and the legend. Empty: classes numbered, shades evenly spaced.
  std::vector<std::string> cause_ids;
  std::vector<double> class_weights;  // K + 1 entries, index 0 = safe
  std::vector<std::uint8_t> covered;  // W * H, 1 = credited; empty = none
  std::vector<std::vector<Cell>> trails;  // per agent, oldest first; the last is where it is
  std::vector<bool> alive;                // per agent; empty = all
  std::vector<Cell> failure_cells;        // where failures happened (ringed); may repeat
  std::string title;
  std::vector<std::string> caption;       // lines below the map (an animation's step)
};

// A scene of a map alone under the given true tables.
Scene make_scene(const Map& map, const semantics::Tables& truth);
// The world's current map, coverage and agents (trails of one cell each; extend them with
// TrailRecorder).
Scene make_scene(const CoverageWorld& world);

// Records the positions of a world's agents step by step.
class TrailRecorder {
 public:
  void record(const CoverageWorld& world);  // call after reset() and after every step()
  void clear() { trails_.clear(); }
  const std::vector<std::vector<Cell>>& trails() const { return trails_; }

 private:
  std::vector<std::vector<Cell>> trails_;
};

struct RenderOptions {
  int cell_size = 28;  // pixels per cell
  bool legend = true;
  bool grid_lines = true;
  // The page is at least this large (frames of one animation keep one size whatever their
  // caption); the drawing stays at the top left.
  int min_width = 0, min_height = 0;
};

// The size in pixels of the page render_image and render_rgb draw the scene on (the map, the
// legend beside it, the title above and the caption below, never cut off).
struct PageSize {
  int width = 0, height = 0;
};
PageSize page_size(const Scene& scene, const RenderOptions& options = {});

// Writes the scene; the format follows the extension: .png, .svg or .pdf. Throws
// std::invalid_argument for another extension, std::runtime_error naming the file if Cairo fails.
void render_image(const Scene& scene, const std::string& path, const RenderOptions& options = {});

// The picture render_image writes as .png, as pixels: height rows of width RGB triples, top row
// first (for video recorders: Gymnasium's render_mode "rgb_array"). Throws as render_image does.
struct RgbImage {
  int width = 0, height = 0;
  std::vector<std::uint8_t> pixels;  // height * width * 3
};
RgbImage render_rgb(const Scene& scene, const RenderOptions& options = {});
// The same picture encoded as PNG, in memory (frames of a page).
std::string render_png(const Scene& scene, const RenderOptions& options = {});

// Draws a width x height picture with `draw` (on a white page) and writes it in the format of
// the path's extension (.png, .svg or .pdf, any case) like every other file: encoded in memory,
// then a temporary file renamed into place, the replaced file's mode kept, the real errno on
// failure, so a failed drawing never leaves half an image (semantics::write_file_atomic). The
// shared writer of render_image and the figures. Throws std::invalid_argument for another
// extension or a size outside 1..32767 (Cairo's limit), std::runtime_error naming the file if
// Cairo or the write fails. The folder must exist.
void write_drawing(const std::string& path, int width, int height,
                   const std::function<void(_cairo*)>& draw);

// Text picture, one line per row: '.' safe, ':' credited safe cell, '+' a safe cell on a trail
// but not credited (coverage loss), hazard classes as in map_from_rows ('1'..'9', 'A'..), agents
// 'a'..'z' (the lowest index wins a shared cell), '#' an aborted agent. With `color`, ANSI
// background colours by severity. A legend line per class follows.
std::string render_ascii(const Scene& scene, bool color = false);

// Colour in sRGB, components in [0, 1].
struct Rgb {
  double r = 0, g = 0, b = 0;
};
// The sequential map at t in [0, 1] (clamped): a path through CIELAB whose lightness L* falls
// linearly from 84 (t = 0, light sand) to 22 (t = 1, dark plum-navy) with the hue turning through
// orange and red, every point inside sRGB; equal steps in t are equal steps in lightness.
Rgb sequential_color(double t);
// CIE L* (0..100) of an sRGB colour (D65): how light it looks.
double lightness(Rgb c);
// The colour of every hazard class 1..K (index 0, safe, unused) for weights w_k (K + 1 entries;
// empty: evenly spaced). Class k sits at t_k = u_k / 4 + 3 r_k / 4 on sequential_color, u_k its
// weight scaled to [0, 1] over the classes and r_k its rank by weight scaled likewise (ties by
// index): the order follows w, a large gap in w shows, and classes adjacent in rank are at least
// 0.75 / (K - 1) apart (46 / (K - 1) in L*) even when their w are nearly equal.
std::vector<Rgb> class_colors(const std::vector<double>& weights, int num_causes);

}  // namespace fmea::env
