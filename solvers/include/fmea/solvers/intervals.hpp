// Uncertainty of calibrated entries: an interval per supported entry of w_cm and w_me at a chosen
// level, from the Laplace approximation of the anchored objective at its optimum.
//
// exp(-J(W)) (J of calibration_options.hpp: data term + prior_strength * KL anchor) is read as an
// unnormalized posterior over the tables. At the optimum W* it is approximated by a Gaussian whose
// precision is J's Hessian in the logit parameterization; mapped to the simplex through the
// softmax Jacobian S = diag(w) - w w^T this gives Cov(w) = S H_logit^+ S. At a stationary point
// on the simplex (KKT: the gradient is constant over a row's support) this equals the inverse of
// J's Hessian on the tangent space of the simplex, which is what is computed: the Hessian of J in
// the entries (central differences of its exact gradient) restricted to directions that keep every
// row summing to 1. Each entry's interval is then made on its logit scale and mapped back,
//   [sigmoid(logit w - z sd / (w (1 - w))), sigmoid(logit w + z sd / (w (1 - w)))],
// so that it stays inside (0, 1) and is skewed away from 0 and 1 as the posterior is.
//
// There is no exact Dirichlet form: the anchor KL(W || W0) is not the Dirichlet prior's
// KL(W0 || W), so even where rows separate the posterior is not a Dirichlet.
//
// When it is poor: with few events in a row the posterior is the anchor's, far from Gaussian for
// small entries; tables not at the optimum (max_step > 0, or not converged) are refused. Measured
// coverage is in docs/RESULTS.md ("Interval coverage").
#pragma once

#include "fmea/semantics/tables.hpp"
#include "fmea/solvers/accuracy.hpp"
#include "fmea/solvers/calibration_options.hpp"
#include "fmea/solvers/event_statistics.hpp"

#include <nlohmann/json_fwd.hpp>

#include <string>

namespace fmea::solvers {

struct EntryIntervals {
  double level = 0.95;
  std::string method = "laplace-logit";
  // Per entry, shaped like w_cm (|C| x |M|) and w_me (|M| x |E|). Outside the support: NaN. An
  // entry that is its row's only supported one is 1 with sd 0 and the interval [1, 1].
  semantics::Matrix cm_sd, me_sd;        // standard deviation under the Laplace approximation
  semantics::Matrix cm_lower, cm_upper;  // the interval at `level`
  semantics::Matrix me_lower, me_upper;
};

// Intervals at `level` (in (0, 1)) for `calibrated`, the optimum of the objective with anchor
// `prior` on `statistics` under `options` (a Calibrator's result with options.max_step == 0).
// Throws std::invalid_argument if the arguments do not match (as evaluate_objective), if the level
// is outside (0, 1), if max_step is set, or if the Hessian on the tangent space is not positive
// definite (the tables are not at a minimum).
//
// `accuracy` (a CalibrationReport's): the accuracies the calibration used. Where one was
// estimated from audits its uncertainty is part of the intervals: the objective's Hessian is
// taken over the tables and that accuracy together (its curvature in the accuracy, and the
// tables' gradients' change with it, by differences of rebuilt objectives), the audits adding
// 1 / sd^2 on the accuracy's diagonal, and the tables' covariance is that joint precision's
// inverse restricted to them (the Schur complement): so a table that trades with the accuracy
// (P(E|M) with the effect accuracy, exactly, when every link is present) gets the accuracy's
// uncertainty in its intervals. Without it (nullptr, or nothing estimated) the options'
// accuracies are taken as known.
EntryIntervals calibration_intervals(const semantics::Tables& calibrated,
                                     const semantics::Tables& prior,
                                     const EventStatistics& statistics,
                                     const CalibrationOptions& options, double level = 0.95,
                                     const DiagnosticAccuracy* accuracy = nullptr);

}  // namespace fmea::solvers

namespace fmea::solvers {

// The intervals as the calibration report's "intervals" object (docs/formats.md): level, method,
// per-table lower/upper/sd matrices (null outside the support) and the list of entries whose
// prior value lies outside its interval.
nlohmann::json intervals_to_json(const EntryIntervals& intervals, const semantics::Tables& prior,
                                 const semantics::Tables& calibrated);

// Text for the command line: every calibrated entry (rows with a single link are fixed and left
// out) as prior -> calibrated [lower, upper], marked * where the prior lies outside.
std::string format_intervals(const EntryIntervals& intervals, const semantics::Tables& prior,
                             const semantics::Tables& calibrated);

}  // namespace fmea::solvers
