// Calibrator: corrects a mis-specified prior from weak event supervision (section III-A, eq. (5)),
// minimizing the objective of calibration_options.hpp with Ceres (default) or NLopt.
//
//   fmea::solvers::Calibrator calibrator;                       // Ceres, prior_strength 20
//   CalibrationReport r = calibrator.calibrate(prior, events);  // offline: a whole log
//   if (!r.converged) ...                                       // a numerical status, not thrown
//   save_graph(graph_from_tables(r.tables), "calibrated.json");
//
// How it solves: the objective is split into independent blocks of rows. With known causes and
// reported modes every row of w_cm and w_me is its own block (the data term separates), solved
// alone; events that report an effect without a mode, cause beliefs, or the marginal noise model
// with mode_accuracy < 1 couple rows, and each connected group of coupled rows is one block,
// minimized jointly over all its rows (CoupledSolve::kJoint) or by EM (kEm, one solve per row
// per iteration). Either way the result is a stationary point of the same objective, checked by
// its KKT residual, whatever the backend. Rows are parameterized so that they are exactly on the
// simplex (per-row softmax over the supported entries for (L)BFGS; bounds plus equality
// constraints for SLSQP) and entries outside the support are never touched. docs/calibration.md
// has the details and the measured speed.
//
// A Calibrator keeps its solver objects (Ceres GradientProblems, NLopt optimizers, one per problem
// size) between calls, so repeated calls (the online calibrator) do not rebuild them. It is not
// thread-safe; use one per thread.
#pragma once

#include "fmea/semantics/distance.hpp"
#include "fmea/semantics/events.hpp"
#include "fmea/semantics/tables.hpp"
#include "fmea/solvers/accuracy.hpp"
#include "fmea/solvers/calibration_options.hpp"
#include "fmea/solvers/event_statistics.hpp"
#include "fmea/solvers/objective.hpp"

#include <cstddef>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace fmea::solvers {

struct EntryChange {
  std::string table;  // "w_cm" or "w_me"
  int row = 0;        // cause (w_cm) or mode (w_me) index
  int col = 0;        // mode (w_cm) or effect (w_me) index
  double prior = 0.0;
  double calibrated = 0.0;
  double reference = std::numeric_limits<double>::quiet_NaN();  // NaN without a reference
};

struct CalibrationReport {
  // Calibrated tables: the prior's schema, support and severities.
  semantics::Tables tables;

  // ---- The solve ----
  std::string backend;       // "ceres", "nlopt-lbfgs" or "nlopt-slsqp"
  bool converged = false;    // every block ended at a stationary point (kkt_residual small)
  std::string termination;   // why the solvers stopped (the first failing block's reason if any)
  int iterations = 0;        // summed over blocks (NLopt: objective evaluations)
  int evaluations = 0;       // objective and gradient evaluations, summed over blocks
  int blocks = 0;            // independent subproblems solved
  int coupled_blocks = 0;    // of which with more than one free row
  // Largest |gradient in logits| of a block objective divided by the block's weight, at the
  // optimum found (before the step bound): how far from the KKT conditions the solvers stopped.
  double kkt_residual = 0.0;
  double solve_seconds = 0.0;  // in the solvers
  double total_seconds = 0.0;  // the whole call

  // ---- The objective ----
  ObjectiveValue objective;        // at the returned tables
  ObjectiveValue start_objective;  // at the starting tables
  DataSummary data;                // effective prior strength, events in the data term

  // ---- The events ----
  std::size_t events = 0;                // given
  std::size_t events_gated_out = 0;      // confidence < tau_conf
  std::size_t events_uninformative = 0;  // used, but neither mode nor effect reported
  std::size_t belief_events = 0;         // in the data term with a cause belief

  // ---- The diagnostic ----
  // The accuracies the noise model used: estimated from the log's audits where it has some (and
  // options.accuracy_from_audits), else the options' values, marked as assumed.
  DiagnosticAccuracy accuracy;

  // ---- The step bound ----
  int step_limited_rows = 0;           // rows scaled down to max_step
  double max_change_from_start = 0.0;  // largest |returned - start| over all entries

  // ---- Changes from the prior ----
  semantics::Matrix change_cm;      // calibrated - prior, |C| x |M|
  semantics::Matrix change_me;      // calibrated - prior, |M| x |E|
  std::vector<EntryChange> moved;   // |change| > moved_threshold, w_cm then w_me, row-major
  double max_abs_change = 0.0;
  // Calibrated vs prior: per-row L1, max and KL(calibrated || prior).
  semantics::TableDistance to_prior;
  // With a reference (e.g. the true tables): prior vs reference and calibrated vs reference.
  std::optional<semantics::TableDistance> prior_to_reference;
  std::optional<semantics::TableDistance> to_reference;
};

class Calibrator {
 public:
  // Throws std::invalid_argument with what options.is_valid() reports.
  explicit Calibrator(CalibrationOptions options = {});
  ~Calibrator();
  Calibrator(Calibrator&&) noexcept;
  Calibrator& operator=(Calibrator&&) noexcept;

  const CalibrationOptions& options() const { return options_; }

  // Offline: anchored at and started from `prior`, on all `events` (gated with options().gating).
  CalibrationReport calibrate(const semantics::Tables& prior,
                              const std::vector<semantics::Event>& events,
                              const semantics::Tables* reference = nullptr);

  // General form: anchored at `prior`, warm-started from `start` (same schema and support; the
  // step bound is measured from it), on aggregated statistics gated as options().gating.
  // Throws std::invalid_argument if the tables or statistics do not match.
  CalibrationReport calibrate(const semantics::Tables& prior, const semantics::Tables& start,
                              const EventStatistics& statistics,
                              const semantics::Tables* reference = nullptr);

 private:
  class Impl;
  CalibrationOptions options_;
  std::unique_ptr<Impl> impl_;
};

// One-shot convenience: Calibrator(options).calibrate(prior, events, reference).
CalibrationReport calibrate(const semantics::Tables& prior,
                            const std::vector<semantics::Event>& events,
                            const CalibrationOptions& options = {},
                            const semantics::Tables* reference = nullptr);

}  // namespace fmea::solvers
