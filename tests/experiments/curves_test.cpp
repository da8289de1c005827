// `fmeanet curves` on the tiny preset: the runs trained (and reused when asked again), the
// curve's points computed from the runs' own train.csv, the references equal to a direct
// evaluation of the reference planners, the figures written.
#include "fmea/experiments/curves.hpp"
#include "fmea/experiments/figures.hpp"
#include "fmea/experiments/reproduce.hpp"

#include "table_specs.hpp"

#include "fmea/policy/evaluate.hpp"
#include "fmea/semantics/json_io.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

namespace fmea::experiments {
namespace {

namespace fs = std::filesystem;

std::vector<std::vector<std::string>> read_rows(const std::string& path) {
  std::ifstream in(path);
  std::vector<std::vector<std::string>> rows;
  std::string line;
  while (std::getline(in, line)) {
    std::vector<std::string> cells;
    std::stringstream s(line);
    std::string cell;
    while (std::getline(s, cell, ',')) cells.push_back(cell);
    rows.push_back(cells);
  }
  return rows;
}

// The value a curve shows at a logged iteration: the last value of an iteration in which an
// episode ended, at or before it (the first such value before any).
double carried(const std::map<std::string, std::vector<double>>& cols, const std::string& y,
               std::size_t i) {
  const auto& episodes = cols.at("charts/episodes");
  for (std::size_t k = i + 1; k-- > 0;) {
    if (episodes[k] > 0) return cols.at(y)[k];
  }
  for (std::size_t k = 0; k < episodes.size(); ++k) {
    if (episodes[k] > 0) return cols.at(y)[k];
  }
  return 0.0;
}

// Figures are written like every other file (env::write_drawing): PNG, SVG and PDF by extension,
// a folder named like a figure refused and left alone, a replaced figure's mode kept, a missing
// folder created (the figures of reproduce and curves go into their own folders).
TEST(PlotSeries, WritesEachFormatThroughTheAtomicWriter) {
  const fs::path dir =
      fs::path(::testing::TempDir()) / ("fmeanet-plot-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  const std::vector<Series> series = {{"a", {0, 1, 2}, {1, 2, 3}, {0.1, 0.1, 0.1}},
                                      {"b", {0, 1, 2}, {3, 2, 1}, {}}};
  PlotOptions plot;
  plot.title = "t";
  const std::string png = (dir / "sub" / "f.png").string();
  plot_series(series, plot, png);
  EXPECT_EQ(semantics::read_file(png).substr(1, 3), "PNG");
  plot_series(series, plot, (dir / "f.svg").string());
  EXPECT_NE(semantics::read_file((dir / "f.svg").string()).find("<svg"), std::string::npos);
  plot_series(series, plot, (dir / "f.pdf").string());
  EXPECT_EQ(semantics::read_file((dir / "f.pdf").string()).substr(0, 4), "%PDF");
  EXPECT_THROW(plot_series(series, plot, (dir / "f.bmp").string()), std::invalid_argument);
  fs::create_directories(dir / "folder.png");
  try {
    plot_series(series, plot, (dir / "folder.png").string());
    ADD_FAILURE() << "a folder was replaced by a figure";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("folder.png"), std::string::npos) << e.what();
  }
  EXPECT_TRUE(fs::is_directory(dir / "folder.png"));
  fs::permissions(png, fs::perms::owner_read | fs::perms::owner_write);
  plot_series(series, plot, png);
  EXPECT_EQ(fs::status(png).permissions() & fs::perms::all,
            fs::perms::owner_read | fs::perms::owner_write);
  for (const auto& e : fs::directory_iterator(dir / "sub")) {
    EXPECT_EQ(e.path().filename(), "f.png") << "left behind: " << e.path();
  }
  if (!HasFailure()) fs::remove_all(dir);
}

TEST(CurvesTiny, TrainsThenReusesAndDrawsTheRunsWithTheReferences) {
  const char* exe = std::getenv("FMEANET_LEARN");
  ASSERT_NE(exe, nullptr) << "FMEANET_LEARN must name the fmeanet-learn binary";
  CurvesOptions o;
  o.preset = "tiny";
  o.methods = {"fmea-net", "task-only"};
  o.seeds = 2;
  o.jobs = 2;
  o.smooth = 1;
  o.out = (fs::temp_directory_path() / ("fmea_curves_tiny_" + std::to_string(::getpid())))
              .string();
  fs::remove_all(o.out);
  o.learn_exe = exe;
  ASSERT_EQ(run_curves(o), 0) << "see " << o.out << "/curves.log";
  for (const char* f : {"curves.csv", "references.csv", "curves.md", "curves_coverage.png",
                        "curves_violations.png"}) {
    EXPECT_TRUE(fs::exists(o.out + "/" + f)) << f;
  }

  // Each method's last point: the mean over its two seeds of what their train.csv logged.
  ReproduceOptions ro;
  ro.preset = o.preset;
  ro.out = o.out;
  const auto preset = reproduce_preset(o.preset);
  const auto rows = read_rows(o.out + "/curves.csv");
  ASSERT_GT(rows.size(), 2u);
  EXPECT_EQ(rows[0][0], "method");
  for (const auto& method : o.methods) {
    std::vector<std::map<std::string, std::vector<double>>> runs;
    for (int seed = 1; seed <= o.seeds; ++seed) {
      const auto c = internal::planned_run(internal::base_config(method, preset, ro), seed, o.out);
      runs.push_back(read_csv_columns(c.out + "/train.csv"));
    }
    const std::vector<std::string>* last = nullptr;
    int points = 0;
    for (const auto& r : rows) {
      if (r[0] != method) continue;
      last = &r;
      ++points;
    }
    ASSERT_NE(last, nullptr) << method;
    const std::size_t n = runs[0].at("agent_steps").size();
    EXPECT_EQ(points, static_cast<int>(n)) << method;
    EXPECT_EQ(std::stod((*last)[1]), runs[0].at("agent_steps")[n - 1]) << method;
    const double coverage = 50.0 * (carried(runs[0], "charts/safe_coverage", n - 1) +
                                    carried(runs[1], "charts/safe_coverage", n - 1));
    const double violations = 0.5 * (carried(runs[0], "charts/violations", n - 1) +
                                     carried(runs[1], "charts/violations", n - 1));
    EXPECT_NEAR(std::stod((*last)[3]), coverage, 1e-3) << method;
    EXPECT_NEAR(std::stod((*last)[5]), violations, 1e-3) << method;
  }

  // The references are the planners on the ID suite of the same world.
  const auto world = internal::planned_run(internal::base_config("fmea-net", preset, ro), 1, o.out);
  policy::EvalOptions eo;
  eo.suite = "ID";
  eo.num_maps = preset.eval_maps;
  eo.episodes_per_map = preset.episodes_per_map;
  const auto refs = read_rows(o.out + "/references.csv");
  ASSERT_EQ(refs.size(), 4u);
  const auto oracle =
      policy::evaluate_reference(world, env::ReferencePolicy::kOracleSafe, "", o.lambda, eo);
  EXPECT_EQ(refs[1][0], "oracle-safe");
  EXPECT_NEAR(std::stod(refs[1][2]), oracle.safe_coverage.mean, 1e-3);

  // Asked again: nothing to train, the same curves.
  const auto mtime = fs::last_write_time(world.out + "/train.csv");
  const std::string before = [&] {
    std::ifstream in(o.out + "/curves.csv");
    return std::string(std::istreambuf_iterator<char>(in), {});
  }();
  ASSERT_EQ(run_curves(o), 0);
  EXPECT_EQ(fs::last_write_time(world.out + "/train.csv"), mtime);
  std::ifstream again(o.out + "/curves.csv");
  EXPECT_EQ(std::string(std::istreambuf_iterator<char>(again), {}), before);

  CurvesOptions bad = o;
  bad.methods = {"fmea-nett"};
  std::string error;
  EXPECT_FALSE(bad.is_valid(&error));
  EXPECT_NE(error.find("fmea-nett"), std::string::npos) << error;
  bad = o;
  bad.smooth = 0;
  EXPECT_THROW(run_curves(bad), std::invalid_argument);
  if (!HasFailure()) fs::remove_all(o.out);  // kept for a look when something failed
}

}  // namespace
}  // namespace fmea::experiments
