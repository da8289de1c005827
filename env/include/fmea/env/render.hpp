// Drawing maps, agents and their trails: PNG / SVG / PDF through Cairo (Fig. 1 of the paper) and
// ASCII for the terminal.
//
// Hazards are coloured by the risk weight w_k of their class (expected severity of the cause under
// the given tables), from pink (lowest) through brown to black (highest) as in Fig. 1; safe cells
// are light, credited (covered) safe cells a little darker; start cells are outlined; each agent
// has its own colour, its trail is a line through the cells it occupied and its current cell a
// disc (a cross once it aborted). A legend lists the causes with w_k.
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
  std::string title;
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
};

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

// Colour of a class in [0, 1]^3 (pink -> brown -> black by normalized weight).
struct Rgb {
  double r = 0, g = 0, b = 0;
};
Rgb hazard_color(double weight, double min_weight, double max_weight);

}  // namespace fmea::env
