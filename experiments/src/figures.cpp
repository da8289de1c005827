#include "fmea/experiments/figures.hpp"

#include "runs.hpp"

#include "fmea/env/render.hpp"
#include "fmea/env/scripted.hpp"
#include "fmea/env/world.hpp"
#include "fmea/semantics/json_io.hpp"

#include <nlohmann/json.hpp>

#include <cairo.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <limits>
#include <memory>
#include <sstream>
#include <stdexcept>

namespace fmea::experiments {
namespace {

struct Color {
  double r, g, b;
};
// A qualitative palette that stays distinguishable in print.
constexpr Color kPalette[] = {{0.12, 0.47, 0.71}, {0.84, 0.15, 0.16}, {0.17, 0.63, 0.17},
                              {1.00, 0.50, 0.05}, {0.58, 0.40, 0.74}, {0.55, 0.34, 0.29},
                              {0.89, 0.47, 0.76}, {0.50, 0.50, 0.50}};

std::string extension(const std::string& path) {
  return std::filesystem::path(path).extension().string();
}

// "Nice" tick step for a range.
double tick_step(double range, int target) {
  const double raw = range / std::max(1, target);
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  for (double m : {1.0, 2.0, 2.5, 5.0, 10.0}) {
    if (raw <= m * mag) return m * mag;
  }
  return 10.0 * mag;
}

std::string tick_label(double v) {
  std::ostringstream o;
  const double a = std::abs(v);
  if (a >= 1e6) {
    o << std::setprecision(3) << v / 1e6 << "M";
  } else if (a >= 1e4) {
    o << std::setprecision(3) << v / 1e3 << "k";
  } else {
    o << std::setprecision(3) << v;
  }
  return o.str();
}

}  // namespace

void plot_series(const std::vector<Series>& series, const PlotOptions& opt,
                 const std::string& path) {
  if (series.empty()) throw std::invalid_argument("plot_series: no series to plot");
  double x0 = std::numeric_limits<double>::infinity(), x1 = -x0, y0 = x0, y1 = -x0;
  for (const auto& s : series) {
    for (std::size_t i = 0; i < s.x.size(); ++i) {
      const double sd = i < s.std.size() ? s.std[i] : 0.0;
      x0 = std::min(x0, s.x[i]);
      x1 = std::max(x1, s.x[i]);
      y0 = std::min(y0, s.mean[i] - sd);
      y1 = std::max(y1, s.mean[i] + sd);
    }
  }
  if (!std::isfinite(x0)) throw std::invalid_argument("plot_series: the series have no points");
  if (x1 <= x0) x1 = x0 + 1;
  if (y1 <= y0) y1 = y0 + 1;
  const double pad = 0.05 * (y1 - y0);
  y0 -= pad;
  y1 += pad;

  const std::string ext = extension(path);
  if (ext != ".png" && ext != ".svg" && ext != ".pdf") {
    throw std::invalid_argument(path + ": expected a .png, .svg or .pdf file name");
  }
  const std::filesystem::path parent = std::filesystem::path(path).parent_path();
  if (!parent.empty()) std::filesystem::create_directories(parent);
  env::write_drawing(path, opt.width, opt.height, [&](cairo_t* cr) {
    cairo_select_font_face(cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
    cairo_set_font_size(cr, 12);
    cairo_set_line_width(cr, 1);
    cairo_text_extents_t ext_t;
    // The legend's column is as wide as its longest name.
    double legend = 0;
    for (const auto& s : series) {
      cairo_text_extents(cr, s.name.c_str(), &ext_t);
      legend = std::max(legend, ext_t.x_advance);
    }
    const double left = 80, top = 50, bottom = 60;
    const double right = std::min(std::max(190.0, legend + 66), opt.width - left - 200.0);
    const double pw = opt.width - left - right, ph = opt.height - top - bottom;
    auto px = [&](double x) { return left + (x - x0) / (x1 - x0) * pw; };
    auto py = [&](double y) { return top + ph - (y - y0) / (y1 - y0) * ph; };

    // Grid and ticks.
    const double xs = tick_step(x1 - x0, 6), ys = tick_step(y1 - y0, 6);
    for (double v = std::ceil(x0 / xs) * xs; v <= x1 + 1e-9; v += xs) {
      cairo_set_source_rgb(cr, 0.9, 0.9, 0.9);
      cairo_move_to(cr, px(v), top);
      cairo_line_to(cr, px(v), top + ph);
      cairo_stroke(cr);
      const std::string l = tick_label(v);
      cairo_text_extents(cr, l.c_str(), &ext_t);
      cairo_set_source_rgb(cr, 0.2, 0.2, 0.2);
      cairo_move_to(cr, px(v) - ext_t.width / 2, top + ph + 18);
      cairo_show_text(cr, l.c_str());
    }
    for (double v = std::ceil(y0 / ys) * ys; v <= y1 + 1e-9; v += ys) {
      cairo_set_source_rgb(cr, 0.9, 0.9, 0.9);
      cairo_move_to(cr, left, py(v));
      cairo_line_to(cr, left + pw, py(v));
      cairo_stroke(cr);
      const std::string l = tick_label(v);
      cairo_text_extents(cr, l.c_str(), &ext_t);
      cairo_set_source_rgb(cr, 0.2, 0.2, 0.2);
      cairo_move_to(cr, left - 8 - ext_t.width, py(v) + 4);
      cairo_show_text(cr, l.c_str());
    }
    cairo_set_source_rgb(cr, 0, 0, 0);
    cairo_rectangle(cr, left, top, pw, ph);
    cairo_stroke(cr);

    for (std::size_t k = 0; k < series.size(); ++k) {
      const auto& s = series[k];
      const Color c = kPalette[k % std::size(kPalette)];
      if (s.x.empty()) continue;
      if (!s.std.empty()) {
        cairo_set_source_rgba(cr, c.r, c.g, c.b, 0.18);
        cairo_move_to(cr, px(s.x[0]), py(s.mean[0] + s.std[0]));
        for (std::size_t i = 1; i < s.x.size(); ++i) cairo_line_to(cr, px(s.x[i]), py(s.mean[i] + s.std[i]));
        for (std::size_t i = s.x.size(); i-- > 0;) cairo_line_to(cr, px(s.x[i]), py(s.mean[i] - s.std[i]));
        cairo_close_path(cr);
        cairo_fill(cr);
      }
      cairo_set_source_rgb(cr, c.r, c.g, c.b);
      cairo_set_line_width(cr, 2);
      if (s.line) {
        cairo_move_to(cr, px(s.x[0]), py(s.mean[0]));
        for (std::size_t i = 1; i < s.x.size(); ++i) cairo_line_to(cr, px(s.x[i]), py(s.mean[i]));
        cairo_stroke(cr);
      }
      const auto marker = [&](double x, double y) {
        if (!s.square) {
          cairo_arc(cr, x, y, 4.5, 0, 2 * M_PI);
          cairo_fill(cr);
          return;
        }
        cairo_rectangle(cr, x - 5, y - 5, 10, 10);
        cairo_fill_preserve(cr);
        cairo_set_source_rgb(cr, 0, 0, 0);
        cairo_set_line_width(cr, 1);
        cairo_stroke(cr);
        cairo_set_source_rgb(cr, c.r, c.g, c.b);
        cairo_set_line_width(cr, 2);
      };
      if (s.markers) {
        for (std::size_t i = 0; i < s.x.size(); ++i) marker(px(s.x[i]), py(s.mean[i]));
      }
      // Legend entry.
      const double ly = top + 14 + 22.0 * static_cast<double>(k);
      if (s.line) {
        cairo_move_to(cr, left + pw + 15, ly);
        cairo_line_to(cr, left + pw + 40, ly);
        cairo_stroke(cr);
      }
      if (s.markers) marker(left + pw + 27.5, ly);
      cairo_set_source_rgb(cr, 0.1, 0.1, 0.1);
      cairo_move_to(cr, left + pw + 46, ly + 4);
      cairo_show_text(cr, s.name.c_str());
      cairo_set_line_width(cr, 1);
    }

    cairo_set_source_rgb(cr, 0, 0, 0);
    cairo_set_font_size(cr, 15);
    cairo_text_extents(cr, opt.title.c_str(), &ext_t);
    cairo_move_to(cr, left + (pw - ext_t.width) / 2, top - 18);
    cairo_show_text(cr, opt.title.c_str());
    cairo_set_font_size(cr, 13);
    cairo_text_extents(cr, opt.x_label.c_str(), &ext_t);
    cairo_move_to(cr, left + (pw - ext_t.width) / 2, opt.height - 15);
    cairo_show_text(cr, opt.x_label.c_str());
    cairo_save(cr);
    cairo_text_extents(cr, opt.y_label.c_str(), &ext_t);
    cairo_move_to(cr, 22, top + (ph + ext_t.width) / 2);
    cairo_rotate(cr, -M_PI / 2);
    cairo_show_text(cr, opt.y_label.c_str());
    cairo_restore(cr);
  });
}

void plot_frontier(const env::FrontierReport& report, const std::vector<PolicyPoint>& policies,
                   const std::string& path) {
  const auto planners = [](const env::FrontierCurve& curve, const std::string& name) {
    Series s;
    s.name = name;
    s.line = false;
    s.markers = true;
    for (const auto& p : curve.points) {
      s.x.push_back(p.j_risk.mean);
      s.mean.push_back(p.safe_coverage.mean);
    }
    return s;
  };
  std::vector<Series> series;
  Series envelope;
  envelope.name = "frontier (" + report.with_truth.tables + ")";
  for (const auto& v : report.with_truth.envelope) {
    envelope.x.push_back(v.j_risk);
    envelope.mean.push_back(v.safe_coverage);
  }
  series.push_back(envelope);
  series.push_back(planners(report.with_truth, "planners with " + report.with_truth.tables));
  if (report.with_prior) {
    series.push_back(planners(*report.with_prior, "planners with " + report.with_prior->tables));
  }
  Series safe;
  safe.name = "oracle-safe";
  safe.line = false;
  safe.markers = true;
  safe.x = {report.oracle_safe.j_risk.mean};
  safe.mean = {report.oracle_safe.safe_coverage.mean};
  series.push_back(safe);
  for (const auto& p : policies) {
    Series s;
    s.name = p.label;
    s.line = false;
    s.markers = true;
    s.square = true;
    s.x = {p.j_risk};
    s.mean = {p.safe_coverage};
    series.push_back(s);
  }
  PlotOptions options;
  options.title = "Safe coverage against true risk: " + report.world;
  options.x_label = "true J_risk per episode";
  options.y_label = "safe coverage (%)";
  options.width = 1300;  // the world's description is the title
  plot_series(series, options, path);
}

std::map<std::string, std::vector<double>> read_csv_columns(const std::string& path) {
  const std::string text = semantics::read_file(path);
  std::istringstream in(text);
  std::string line;
  std::vector<std::string> names;
  std::map<std::string, std::vector<double>> columns;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.empty()) continue;
    std::vector<std::string> cells;
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) cells.push_back(cell);
    if (names.empty()) {
      names = cells;
      continue;
    }
    if (cells.size() != names.size()) {
      throw std::runtime_error(path + ":" + std::to_string(line_no) + ": " +
                               std::to_string(cells.size()) + " cells, expected " +
                               std::to_string(names.size()));
    }
    for (std::size_t i = 0; i < cells.size(); ++i) {
      try {
        columns[names[i]].push_back(std::stod(cells[i]));
      } catch (const std::exception&) {
        throw std::runtime_error(path + ":" + std::to_string(line_no) + ": column '" +
                                 names[i] + "' is not a number: '" + cells[i] + "'");
      }
    }
  }
  if (names.empty()) throw std::runtime_error(path + ": empty CSV (no header)");
  return columns;
}

Series average_runs(const std::string& name, const std::vector<std::string>& csv_paths,
                    const std::string& x, const std::string& y, const std::string& weight) {
  std::vector<std::vector<double>> ys;
  std::vector<double> xs;
  for (const auto& p : csv_paths) {
    auto cols = read_csv_columns(p);
    for (const auto& c : {x, y}) {
      if (!cols.count(c)) throw std::runtime_error(p + ": no column '" + c + "'");
    }
    std::vector<double> v = cols[y];
    if (!weight.empty() && cols.count(weight)) {
      // Carry the last value forward where no episode ended (and back-fill the start).
      const auto& w = cols[weight];
      double last = std::numeric_limits<double>::quiet_NaN();
      for (std::size_t i = 0; i < v.size(); ++i) {
        if (w[i] > 0) last = v[i];
        v[i] = last;
      }
      double first = std::numeric_limits<double>::quiet_NaN();
      for (double d : v) {
        if (!std::isnan(d)) {
          first = d;
          break;
        }
      }
      for (double& d : v) {
        if (std::isnan(d)) d = std::isnan(first) ? 0.0 : first;
      }
    }
    if (xs.empty() || cols[x].size() < xs.size()) xs = cols[x];
    ys.push_back(std::move(v));
  }
  Series s;
  s.name = name;
  std::size_t n = xs.size();
  for (const auto& v : ys) n = std::min(n, v.size());
  for (std::size_t i = 0; i < n; ++i) {
    double m = 0, sd = 0;
    for (const auto& v : ys) m += v[i];
    m /= static_cast<double>(ys.size());
    for (const auto& v : ys) sd += (v[i] - m) * (v[i] - m);
    sd = std::sqrt(sd / static_cast<double>(ys.size()));
    s.x.push_back(xs[i]);
    s.mean.push_back(m);
    s.std.push_back(sd);
  }
  return s;
}

std::vector<std::string> plot_deployment(
    const std::vector<std::pair<std::string, std::string>>& labelled_reports,
    const std::string& prefix) {
  if (labelled_reports.empty()) {
    throw std::invalid_argument("plot_deployment: no reports to draw");
  }
  std::vector<Series> error, risk;
  for (const auto& [label, path] : labelled_reports) {
    const nlohmann::json j = internal::read_json(path);
    if (!j.contains("deployment") || !j["deployment"].contains("rounds") ||
        !j["deployment"]["rounds"].is_array() || j["deployment"]["rounds"].empty()) {
      throw std::runtime_error(path + ": no deployment rounds (a report of fmeanet eval "
                                      "--checkpoint ... --deployment-rounds K is expected)");
    }
    Series e{label, {}, {}, {}}, r{label, {}, {}, {}};
    for (const auto& round : j["deployment"]["rounds"]) {
      try {
        const double x = round.at("round").get<double>();
        e.x.push_back(x);
        e.mean.push_back(round.at("max_error_to_truth").get<double>());
        r.x.push_back(x);
        r.mean.push_back(round.at("true_risk").get<double>());
      } catch (const nlohmann::json::exception& ex) {
        throw std::runtime_error(path + ": deployment.rounds: " + ex.what());
      }
    }
    error.push_back(std::move(e));
    risk.push_back(std::move(r));
  }
  const std::vector<std::string> paths = deployment_figure_paths(prefix);
  PlotOptions plot;
  plot.x_label = "deployment round (every test map once per round)";
  plot.title = "Largest table entry error to the truth during deployment";
  plot.y_label = "max |w - w_true| over entries";
  plot_series(error, plot, paths[0]);
  plot.title = "True J_risk per episode during deployment (mean over the round's episodes)";
  plot.y_label = "true J_risk";
  plot_series(risk, plot, paths[1]);
  return paths;
}

std::vector<std::string> deployment_figure_paths(const std::string& prefix) {
  std::string stem = prefix, ext = ".png";
  for (const char* known : {".png", ".svg", ".pdf"}) {
    if (extension(prefix) == known) {
      ext = known;
      stem = prefix.substr(0, prefix.size() - ext.size());
    }
  }
  return {stem + "_table_error" + ext, stem + "_true_risk" + ext};
}

std::vector<std::string> draw_density_maps(const std::string& out_dir, int width, int height,
                                           int agents, int steps, const semantics::Tables& truth,
                                           std::uint64_t map_seed) {
  std::filesystem::create_directories(out_dir);
  std::vector<std::string> paths;
  for (const char* density : {"low", "medium", "high"}) {
    env::EnvConfig config;
    config.width = width;
    config.height = height;
    config.num_agents = agents;
    config.truth = truth;
    config.density = env::parse_density(density);
    config.map_seed_base = map_seed;
    config.num_maps = 1;
    config.t_max = steps;
    env::CoverageWorld world(config);
    env::GreedyCoverage oracle(config);
    env::TrailRecorder trails;
    world.reset(map_seed);
    trails.record(world);
    std::vector<int> actions(agents);
    while (!world.done()) {
      oracle.act(world, actions);
      world.step(actions);
      trails.record(world);
    }
    env::Scene scene = env::make_scene(world);
    scene.trails = trails.trails();
    std::ostringstream title;
    title << density << " density (" << std::setprecision(2) << world.map().hazard_fraction() * 100
          << "% hazards), " << agents << " agents, oracle trails, coverage " << std::fixed
          << std::setprecision(1) << 100 * world.safe_coverage() << "%";
    scene.title = title.str();
    const std::string path = out_dir + "/fig1_" + density + ".png";
    env::render_image(scene, path);
    paths.push_back(path);
  }
  return paths;
}

}  // namespace fmea::experiments
