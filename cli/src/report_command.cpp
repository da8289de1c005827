// `fmeanet report`: one self-contained HTML page about a calibration (fmea::report).
#include "commands.hpp"
#include "values.hpp"

#include "fmea/report/html_report.hpp"
#include "fmea/semantics/events.hpp"
#include "fmea/semantics/json_io.hpp"
#include "fmea/solvers/calibrator.hpp"
#include "fmea/solvers/intervals.hpp"

#include <iostream>
#include <memory>
#include <sstream>

namespace fmea::cli {
namespace {

using namespace fmea::semantics;
using namespace fmea::solvers;

struct ReportArgs {
  std::string prior, calibrated, events, out, scales, title;
  double level = 0.95;
  std::optional<double> prior_strength;
  double tau_conf = 0.5;
  std::optional<double> accuracy;
  bool skip_bad = false;
};

FmeaGraph load_graph_flag(const std::string& path, const char* flag) {
  try {
    return load_graph_or_preset(path);
  } catch (const GraphError& e) {
    throw CliError(std::string(flag) + ": " + e.what());
  }
}

void run_report(const ReportArgs& a) {
  refuse_outputs_over_inputs({{a.out, "--out"}},
                             {{a.prior, "--prior"}, {a.calibrated, "--calibrated"},
                              {a.events, "--events"}, {a.scales, "--scales"}});
  refuse_non_regular_output(a.out, "--out");
  if (!(a.level > 0.0 && a.level < 1.0)) {
    throw CliError("--intervals: level " + std::to_string(a.level) + ", expected (0, 1)");
  }
  CalibrationOptions options;
  if (a.prior_strength) options.prior_strength = *a.prior_strength;
  options.gating.tau_conf = a.tau_conf;
  if (a.accuracy) {  // as calibrate --accuracy: given, the log's audits not used
    options.mode_accuracy = options.effect_accuracy = *a.accuracy;
    options.accuracy_from_audits = false;
  }
  std::string error;
  if (!options.is_valid(&error)) throw CliError(error);

  const FmeaGraph prior_graph = load_graph_flag(a.prior, "--prior");
  const Tables prior = tables_from_graph(prior_graph);
  const Tables calibrated = tables_from_graph(load_graph_flag(a.calibrated, "--calibrated"));
  if (!prior.schema.same_nodes(calibrated.schema) || prior.cm_support != calibrated.cm_support ||
      prior.me_support != calibrated.me_support) {
    throw CliError("--calibrated: " + a.calibrated + " does not have the prior's causes, modes, "
                   "effects and links (in the same order): it is not a calibration of " + a.prior);
  }

  report::ReportInputs in;
  in.prior = &prior_graph;
  in.calibrated = calibrated;
  in.prior_source = a.prior;
  in.calibrated_source = a.calibrated;
  in.events_source = a.events;
  in.tau_conf = a.tau_conf;
  in.scales = load_scales_or_default(a.scales);
  if (!a.title.empty()) in.title = a.title;
  EventLog log;
  if (!a.events.empty()) {
    EventLogOptions lo;
    lo.skip_bad = a.skip_bad;
    log = load_event_log(a.events, prior.schema, lo);
    in.events = &log.events;
    // Intervals belong to the optimum of the objective on these events: solve again from the
    // calibrated tables and use them only if that is where the solve stays.
    const EventStatistics stats = aggregate(log.events, prior.schema, options.gating);
    Calibrator calibrator(options);
    const CalibrationReport re = calibrator.calibrate(prior, calibrated, stats);
    if (re.data.events_in_data > 0) in.accuracy = re.accuracy;
    const double gap = std::max((re.tables.w_cm - calibrated.w_cm).cwiseAbs().maxCoeff(),
                                (re.tables.w_me - calibrated.w_me).cwiseAbs().maxCoeff());
    if (re.data.events_in_data == 0) {
      in.intervals_note = "no event of the log is in the fit";
    } else if (!re.converged || gap > 1e-3) {
      std::ostringstream o;
      o << "the calibrated tables are not the optimum of the objective on these events with "
           "these options (an entry differs by "
        << gap << "); give report the --prior-strength, --tau-conf and --accuracy calibrate used";
      in.intervals_note = o.str();
    } else {
      in.calibrated = re.tables;
      in.intervals = calibration_intervals(re.tables, prior, stats, options, a.level,
                                           &re.accuracy);
    }
  } else {
    in.intervals_note = "no event log given (--events)";
  }
  if (!in.intervals) std::cout << "no intervals: " << in.intervals_note << "\n";

  // Drawn with entries rounded to 3 decimals: the picture is for reading, the tables hold the
  // exact values.
  Tables rounded = in.calibrated;
  rounded.w_cm = (rounded.w_cm.array() * 1000.0).round() / 1000.0;
  rounded.w_me = (rounded.w_me.array() * 1000.0).round() / 1000.0;
  FmeaGraph drawn = graph_from_tables(rounded);
  drawn.set_name(prior_graph.name().empty() ? "calibrated" : prior_graph.name() + " (calibrated)");
  in.graph_svg = report::dot_to_svg(drawn.to_dot());
  write_file_atomic(a.out, report::html_report(in));
  std::cout << "wrote " << a.out << "\n";
}

}  // namespace

void register_report_command(CLI::App& app) {
  auto a = std::make_shared<ReportArgs>();
  auto* r = app.add_subcommand(
      "report", "One self-contained HTML page about a calibration: graph, tables with "
                "intervals, moved entries, worksheet ranking, events per cause");
  r->add_option("--prior", a->prior, "prior graph: JSON file or preset name")->required();
  r->add_option("--calibrated", a->calibrated, "calibrated graph (calibrate --out)")->required();
  r->add_option("--events", a->events, "the event log it was calibrated on (for intervals and "
                                       "event counts)");
  r->add_option("--out", a->out, "HTML file to write")->required();
  r->add_option("--intervals", a->level, "interval level")
      ->check(finite_number())
      ->capture_default_str();
  r->add_option("--prior-strength", a->prior_strength,
                "the prior strength calibrate used (default 20)")
      ->check(finite_number());
  r->add_option("--tau-conf", a->tau_conf, "the confidence gate calibrate used")
      ->check(finite_number())
      ->capture_default_str();
  r->add_option("--accuracy", a->accuracy, "the --accuracy calibrate used (default: estimated from the log's audits, "
                  "else off)")
      ->check(finite_number());
  r->add_option("--scales", a->scales, "rating scales (JSON; default: shipped)");
  r->add_option("--title", a->title, "page title");
  r->add_flag("--skip-bad", a->skip_bad, "skip bad log lines");
  r->callback([a] { run_report(*a); });
}

}  // namespace fmea::cli
