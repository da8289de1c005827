// `fmeanet calibrate` (correct a prior from an event log) and `fmeanet simulate-events` (write a
// synthetic log from a graph, to try the tool without a robot).
#include "commands.hpp"
#include "values.hpp"

#include "fmea/semantics/events.hpp"
#include "fmea/semantics/json_io.hpp"
#include "fmea/semantics/tables.hpp"
#include "fmea/solvers/calibrator.hpp"
#include "fmea/solvers/diagnostic_noise.hpp"
#include "fmea/solvers/intervals.hpp"
#include "fmea/solvers/report.hpp"

#include <nlohmann/json.hpp>

#include <cstdint>
#include <iomanip>
#include <iostream>
#include <memory>
#include <optional>
#include <random>
#include <sstream>

namespace fmea::cli {
namespace {

using namespace fmea::semantics;
using namespace fmea::solvers;

struct CalibrateArgs {
  std::string prior;
  std::string events;
  std::string out;
  std::string solver = "ceres";
  std::string nlopt_algorithm = "lbfgs";
  std::string coupled = "joint";
  std::string noise_model = "marginal";
  std::optional<double> prior_strength;
  std::optional<double> lambda_kl;
  double tau_conf = 0.5;
  std::optional<double> accuracy;
  double max_step = 0.0;
  double threshold = 0.05;
  std::string reference;
  std::string report;
  bool skip_bad = false;
  std::optional<double> intervals;  // level
  std::string worksheet;
  std::string scales;
};

// The flag that sets an option, for error messages that name what the user typed.
std::string flag_of(const std::string& error) {
  static const std::pair<const char*, const char*> kFlags[] = {
      {"prior_strength", "--prior-strength"}, {"lambda_kl", "--lambda-kl"},
      {"tau_conf", "--tau-conf"},             {"mode_accuracy", "--accuracy"},
      {"effect_accuracy", "--accuracy"},      {"max_step", "--max-step"},
      {"moved_threshold", "--threshold"}};
  for (const auto& [name, flag] : kFlags) {
    if (error.rfind(name, 0) == 0) return std::string(flag) + ": ";
  }
  return "";
}

CalibrationOptions make_options(const CalibrateArgs& a) {
  CalibrationOptions o;
  try {
    o.backend = parse_calibration_backend(a.solver);
    o.nlopt_algorithm = parse_nlopt_algorithm(a.nlopt_algorithm);
    o.coupled_solve = parse_coupled_solve(a.coupled);
    o.noise_model = parse_noise_model(a.noise_model);
  } catch (const std::invalid_argument& e) {
    throw CliError(e.what());
  }
  if (a.prior_strength) o.prior_strength = *a.prior_strength;
  o.lambda_kl = a.lambda_kl;
  o.gating.tau_conf = a.tau_conf;
  if (a.accuracy) {  // given: the log's audits, if any, are not used to estimate it
    o.mode_accuracy = o.effect_accuracy = *a.accuracy;
    o.accuracy_from_audits = false;
  }
  o.max_step = a.max_step;
  o.moved_threshold = a.threshold;
  std::string error;
  if (!o.is_valid(&error)) throw CliError(flag_of(error) + error);
  return o;
}

Tables load_tables(const std::string& path_or_preset, const char* flag) {
  try {
    return tables_from_graph(load_graph_or_preset(path_or_preset));
  } catch (const GraphError& e) {
    throw CliError(std::string(flag) + ": " + e.what());
  }
}

void run_calibrate(const CalibrateArgs& a) {
  refuse_outputs_over_inputs(
      {{a.out, "--out"}, {a.report, "--report"}, {a.worksheet, "--worksheet"}},
      {{a.events, "--events"}, {a.prior, "--prior"}, {a.reference, "--reference"},
       {a.scales, "--scales"}});
  refuse_non_regular_output(a.out, "--out");
  refuse_non_regular_output(a.report, "--report");
  refuse_non_regular_output(a.worksheet, "--worksheet");
  const CalibrationOptions options = make_options(a);
  if (a.intervals && !(*a.intervals > 0.0 && *a.intervals < 1.0)) {
    throw CliError("--intervals: level " + std::to_string(*a.intervals) +
                   ", expected a number in (0, 1), e.g. 0.95");
  }
  if (a.intervals && options.max_step > 0.0) {
    throw CliError("--intervals: needs the optimum of the objective; --max-step stops short of "
                   "it (leave --max-step at 0)");
  }
  const RatingScales scales = load_scales_or_default(a.scales);
  // The graph for the worksheet (labels, detection ratings), its tables for the fit.
  FmeaGraph prior_graph;
  Tables prior;
  try {
    prior_graph = load_graph_or_preset(a.prior);
    prior = tables_from_graph(prior_graph);
  } catch (const GraphError& e) {
    throw CliError(std::string("--prior: ") + e.what());
  }
  std::optional<Tables> reference;
  if (!a.reference.empty()) reference = load_tables(a.reference, "--reference");

  EventLogOptions log_options;
  log_options.skip_bad = a.skip_bad;
  const EventLog log = load_event_log(a.events, prior.schema, log_options);
  std::cout << "read " << log.events.size() << " events from " << a.events << " ("
            << log.lines_read << " lines";
  if (log.bad_lines > 0) {
    std::cout << "; skipped " << log.bad_lines << " bad line" << (log.bad_lines == 1 ? "" : "s")
              << ":";
    bool first = true;
    for (const auto& [kind, n] : log.bad_by_kind) {
      std::cout << (first ? " " : ", ") << n << " " << kind;
      first = false;
    }
  }
  std::cout << ")\n";
  for (const auto& e : log.first_errors) std::cout << "  skipped " << e << "\n";

  Calibrator calibrator(options);
  const CalibrationReport report =
      calibrator.calibrate(prior, log.events, reference ? &*reference : nullptr);
  // Without a single event in the data term the optimum is the prior itself: writing it as
  // "calibrated" would pass the prior off as corrected. Refuse, and say which gate took them.
  std::ostringstream gate;
  gate << "--tau-conf " << a.tau_conf;
  if (const std::string why = unused_events_reason(report, log.events.size(), gate.str());
      !why.empty()) {
    std::ostringstream o;
    o << "calibrate: no usable event in " << a.events << ": " << why
      << "; the result would be the prior unchanged, so nothing was written (lower --tau-conf or "
         "give a log with events)";
    throw CliError(o.str());
  }
  std::cout << format_report(report);
  std::optional<EntryIntervals> intervals;
  if (a.intervals) {
    if (!report.converged) {
      std::cerr << "fmeanet: warning: no intervals: the calibration did not converge\n";
    } else {
      const EventStatistics stats = aggregate(log.events, prior.schema, options.gating);
      intervals = calibration_intervals(report.tables, prior, stats, options, *a.intervals,
                                        &report.accuracy);
      std::cout << format_intervals(*intervals, prior, report.tables);
    }
  }

  FmeaGraph calibrated = graph_from_tables(report.tables);
  copy_detection(prior_graph, &calibrated);  // the worksheet's D ratings stay with the links
  calibrated.set_name(prior.schema.name.empty() ? "calibrated" : prior.schema.name + "-calibrated");
  save_graph(calibrated, a.out);
  std::cout << "wrote " << a.out << "\n";
  if (!a.report.empty()) {
    nlohmann::json j = report_to_json(report, options);
    j["inputs"] = {{"prior", a.prior},
                   {"events", a.events},
                   {"reference", a.reference.empty() ? nlohmann::json(nullptr)
                                                     : nlohmann::json(a.reference)},
                   {"out", a.out}};
    if (intervals) j["intervals"] = intervals_to_json(*intervals, prior, report.tables);
    j["log"] = {{"lines_read", log.lines_read},
                {"bad_lines", log.bad_lines},
                {"bad_by_kind", log.bad_by_kind},
                {"first_errors", log.first_errors}};
    write_file_atomic(a.report, j.dump(2) + "\n");
    std::cout << "wrote " << a.report << "\n";
  }
  if (!a.worksheet.empty()) {
    CalibratedIntervals ws_intervals;
    if (intervals) {
      ws_intervals = {intervals->level, intervals->cm_lower, intervals->cm_upper,
                      intervals->me_lower, intervals->me_upper};
    }
    write_file_atomic(a.worksheet,
                      calibrated_worksheet_csv(prior_graph, report.tables,
                                               intervals ? &ws_intervals : nullptr, scales));
    std::cout << "wrote " << a.worksheet << "\n";
  }
  if (!report.converged) {
    std::cerr << "fmeanet: warning: the calibration did not converge (" << report.termination
              << "); the tables were written anyway\n";
    throw CLI::RuntimeError(2);
  }
}

constexpr std::uint64_t kMaxSimulatedEvents = 100'000'000;

constexpr double kDefaultAuditFraction = 0.05;

struct SimulateArgs {
  std::string truth;
  std::size_t n = 20000;
  std::uint64_t seed = 1;
  std::string out;
  // A log as a reliability process keeps one: 5% of the failures audited (their true mode and
  // effect confirmed), which is what lets calibrate estimate the diagnostic's accuracy.
  DiagnosticModel diagnostic = [] {
    DiagnosticModel d;
    d.audit_fraction = kDefaultAuditFraction;
    return d;
  }();
  double belief_sharpness = 0.0;
  double tau_conf = 0.5;
};

// Each event's cause replaced by a belief that puts `sharpness` on the true cause and spreads the
// rest at random, as an imperfect cause recognizer would (seeded from the log's seed).
void to_beliefs(std::vector<Event>* events, int num_causes, double sharpness, std::uint64_t seed) {
  std::mt19937_64 rng(seed ^ 0x9e3779b97f4a7c15ull);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (Event& e : *events) {
    Vector b(num_causes);
    for (int c = 0; c < num_causes; ++c) b[c] = u(rng);
    b *= (1.0 - sharpness) / b.sum();
    b[e.cause] += sharpness;
    e.cause_belief = b / b.sum();
    e.cause = -1;
  }
}

void run_simulate(const SimulateArgs& a) {
  std::string error;
  if (!a.diagnostic.is_valid(&error)) throw CliError("diagnostic: " + error);
  if (!(a.belief_sharpness >= 0.0 && a.belief_sharpness < 1.0)) {
    throw CliError("--belief-sharpness: expected a number in [0, 1), got " +
                   std::to_string(a.belief_sharpness));
  }
  refuse_outputs_over_inputs({{a.out, "--out"}}, {{a.truth, "--truth"}});
  refuse_non_regular_output(a.out, "--out");
  const Tables truth = load_tables(a.truth, "--truth");
  std::vector<Event> events = simulate_events(truth, a.n, a.seed, a.diagnostic);
  if (a.belief_sharpness > 0.0) to_beliefs(&events, truth.num_causes(), a.belief_sharpness, a.seed);
  save_event_log(a.out, truth.schema, events);
  std::cout << "wrote " << events.size() << " events from " << a.truth << " to " << a.out
            << " (seed " << a.seed << ")\n";
  const GatedAccuracy g =
      gated_report_accuracy(a.diagnostic, truth.num_modes(), truth.num_effects(), a.tau_conf);
  std::cout << std::fixed << std::setprecision(1) << 100.0 * g.pass_rate
            << "% of them pass --tau-conf " << std::setprecision(2) << a.tau_conf
            << "; of those, a reported mode is right with probability " << std::setprecision(3)
            << g.mode_accuracy << " and an effect with " << g.effect_accuracy << "\n";
  std::size_t audited = 0;
  for (const Event& e : events) audited += e.confirmed_mode >= 0 ? 1 : 0;
  if (audited > 0) {
    std::cout << audited << " events audited (--audit-fraction " << std::setprecision(2)
              << a.diagnostic.audit_fraction
              << "): calibrate estimates the accuracy from them (--accuracy gives it instead)\n";
  } else {
    std::cout << "no event audited: calibrate takes every gated report as right unless given "
                 "--accuracy\n";
  }
  if (a.belief_sharpness > 0.0) {
    std::cout << "causes are given as beliefs with " << a.belief_sharpness
              << " on the true cause\n";
  }
}

}  // namespace

void register_calibrate_commands(CLI::App& app) {
  auto c = std::make_shared<CalibrateArgs>();
  auto* cal = app.add_subcommand(
      "calibrate", "Correct a prior from an event log (eq. (5): data fit + KL anchor to the prior)");
  cal->add_option("--prior", c->prior, "prior graph: JSON file or preset name")->required();
  cal->add_option("--events", c->events, "event log (JSONL)")->required();
  cal->add_option("--out", c->out, "calibrated graph to write (JSON)")->required();
  cal->add_option("--solver", c->solver, "ceres or nlopt")->capture_default_str();
  cal->add_option("--nlopt-algorithm", c->nlopt_algorithm,
                  "with --solver nlopt: lbfgs (softmax logits) or slsqp (constrained)")
      ->capture_default_str();
  cal->add_option("--coupled", c->coupled,
                  "rows coupled by beliefs or missing modes: joint (one solve) or em")
      ->capture_default_str();
  auto* strength = cal->add_option("--prior-strength", c->prior_strength,
                                   "anchor weight in pseudo-events per row (default 20)")
                       ->check(finite_number());
  auto* lambda = cal->add_option("--lambda-kl", c->lambda_kl,
                                 "the paper's mean-normalized anchor weight (prior strength = "
                                 "lambda * number of events)")
                     ->check(finite_number());
  strength->excludes(lambda);
  cal->add_option("--tau-conf", c->tau_conf, "use events with confidence >= this")
      ->check(finite_number())
      ->capture_default_str();
  cal->add_option("--accuracy", c->accuracy,
                  "diagnostic noise model: probability a gated report is right (default: "
                  "estimated from the log's audited events, confirmed_mode / confirmed_effect; "
                  "off for a kind of report without audits)")
      ->check(finite_number());
  cal->add_option("--noise-model", c->noise_model,
                  "with --accuracy: marginal (true mode summed out) or factorized")
      ->capture_default_str();
  cal->add_option("--max-step", c->max_step,
                  "no entry moves more than this from the prior (0: unbounded)")
      ->check(finite_number())
      ->capture_default_str();
  cal->add_option("--threshold", c->threshold, "report links whose change exceeds this")
      ->check(finite_number())
      ->capture_default_str();
  cal->add_option("--reference", c->reference,
                  "graph to measure the distance to (e.g. the truth): file or preset");
  cal->add_option("--report", c->report, "calibration report to write (JSON)");
  cal->add_flag("--skip-bad", c->skip_bad, "skip bad log lines (counted by kind) instead of failing");
  cal->add_option("--intervals", c->intervals,
                  "an interval per calibrated entry at this level, e.g. 0.95 (Laplace "
                  "approximation; in the text, the report and the worksheet)")
      ->check(finite_number());
  cal->add_option("--worksheet", c->worksheet,
                  "write the worksheet (CSV) with the calibrated occurrence beside the prior's");
  cal->add_option("--scales", c->scales, "rating scales for --worksheet (JSON; default: shipped)");
  cal->callback([c] { run_calibrate(*c); });

  auto s = std::make_shared<SimulateArgs>();
  auto* sim = app.add_subcommand("simulate-events",
                                 "Write a synthetic event log drawn from a graph's tables");
  sim->add_option("--truth", s->truth, "graph to draw from: JSON file or preset name")->required();
  sim->add_option("--n", s->n, "number of events (at most 10^8, about 6 GB in memory)")
      ->check(unsigned_in(0, kMaxSimulatedEvents))
      ->capture_default_str();
  sim->add_option("--seed", s->seed, "random seed")
      ->check(unsigned_in(0, UINT64_MAX))
      ->capture_default_str();
  sim->add_option("--out", s->out, "event log to write (JSONL)")->required();
  sim->add_option("--mode-accuracy", s->diagnostic.mode_accuracy,
                  "probability the diagnostic reports the true mode")
      ->check(finite_number())
      ->capture_default_str();
  sim->add_option("--effect-accuracy", s->diagnostic.effect_accuracy,
                  "probability the diagnostic reports the true effect")
      ->check(finite_number())
      ->capture_default_str();
  sim->add_option("--audit-fraction", s->diagnostic.audit_fraction,
                  "fraction of events whose true mode and effect an audit confirms (written as "
                  "confirmed_mode / confirmed_effect; calibrate estimates the diagnostic's "
                  "accuracy from them)")
      ->check(finite_number())
      ->capture_default_str();
  sim->add_option("--mode-observed", s->diagnostic.mode_observed,
                  "probability the mode is reported at all")
      ->check(finite_number())
      ->capture_default_str();
  sim->add_option("--effect-observed", s->diagnostic.effect_observed,
                  "probability the effect is reported at all")
      ->check(finite_number())
      ->capture_default_str();
  sim->add_option("--correct-confidence-low", s->diagnostic.correct_confidence_low,
                  "right reports get confidence uniform in [this, 1]")
      ->check(finite_number())
      ->capture_default_str();
  sim->add_option("--wrong-confidence-high", s->diagnostic.wrong_confidence_high,
                  "wrong reports get confidence uniform in [0, this]")
      ->check(finite_number())
      ->capture_default_str();
  sim->add_option("--belief-sharpness", s->belief_sharpness,
                  "write cause beliefs with this weight on the true cause (0: known causes)")
      ->check(finite_number())
      ->capture_default_str();
  sim->add_option("--tau-conf", s->tau_conf, "gate to describe the log's accuracy for")
      ->check(finite_number())
      ->capture_default_str();
  sim->callback([s] { run_simulate(*s); });
}

}  // namespace fmea::cli
