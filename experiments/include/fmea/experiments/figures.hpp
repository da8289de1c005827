// Figures of the paper drawn with Cairo: training curves (Fig. 2) and hazard maps at three
// densities (Fig. 1, through fmea::env's renderer).
#pragma once

#include "fmea/env/frontier.hpp"
#include "fmea/semantics/tables.hpp"

#include <map>
#include <string>
#include <utility>
#include <vector>

namespace fmea::experiments {

// One line of a plot: mean over seeds with a +- std band (std may be empty); `markers` draws a
// dot at every point (an outlined square with `square`), `line` joins them (a scatter is markers
// without line).
struct Series {
  std::string name;
  std::vector<double> x, mean, std;
  bool line = true;
  bool markers = false;
  bool square = false;
};

struct PlotOptions {
  std::string title;
  std::string x_label = "environment steps";
  std::string y_label;
  int width = 900, height = 560;
};

// Writes a PNG (or SVG/PDF by extension) with axes, ticks, one coloured line and band per series
// and a legend. Throws std::invalid_argument for empty series or another extension,
// std::runtime_error naming the file if Cairo cannot write it.
void plot_series(const std::vector<Series>& series, const PlotOptions& options,
                 const std::string& path);

// The planners' frontier (fmea/env/frontier.hpp) as a figure: safe coverage (%) against true
// J_risk, the truth sweep's planners as dots with its envelope as a line, the prior sweep's
// planners (when measured) as dots, oracle-safe, and one outlined square per labelled policy
// (label, J_risk, safe coverage %). Writes PNG/SVG/PDF by the extension of `path`.
struct PolicyPoint {
  std::string label;
  double j_risk = 0.0;
  double safe_coverage = 0.0;
};
void plot_frontier(const env::FrontierReport& report, const std::vector<PolicyPoint>& policies,
                   const std::string& path);

// Columns of a training CSV (OUT/train.csv) by name. Throws std::runtime_error naming the file
// and line of a malformed row.
std::map<std::string, std::vector<double>> read_csv_columns(const std::string& path);

// Mean and population std over runs of column `y` against column `x`, the runs cut to the
// shortest; rows with `weight_column` == 0 (e.g. iterations in which no episode ended) carry the
// previous value forward.
Series average_runs(const std::string& name, const std::vector<std::string>& csv_paths,
                    const std::string& x, const std::string& y,
                    const std::string& weight_column = "");

// The deployment figure (issue 13, docs/reproduce.md "Deployment protocol"): from reports of
// `fmeanet eval --deployment-rounds K` (one per method or setting, each with its label), the
// largest table error to the truth and the mean true J_risk against the deployment round, one
// line per report. Writes PREFIX_table_error.png and PREFIX_true_risk.png (or .svg/.pdf when
// PREFIX ends in one) and returns their paths. Throws std::runtime_error naming the report that
// cannot be read or has no deployment rounds, std::invalid_argument for no reports.
std::vector<std::string> plot_deployment(
    const std::vector<std::pair<std::string, std::string>>& labelled_reports,
    const std::string& prefix);
// The two files plot_deployment writes for `prefix`: table error, then true J_risk.
std::vector<std::string> deployment_figure_paths(const std::string& prefix);

// Fig. 1: one PNG per density ("low", "medium", "high") of a width x height test map with
// `agents` agents and their trails after `steps` steps of the greedy coverage oracle, hazards
// coloured by their severity under `truth`. Returns the paths written.
std::vector<std::string> draw_density_maps(const std::string& out_dir, int width, int height,
                                           int agents, int steps, const semantics::Tables& truth,
                                           std::uint64_t map_seed);

}  // namespace fmea::experiments
