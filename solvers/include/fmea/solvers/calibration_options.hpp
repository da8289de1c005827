// CalibrationOptions: every setting of the calibration problem (eq. (5) of the paper) and of the
// solvers that minimize it, with defaults. Checked once, by is_valid(), when a Calibrator is made.
//
// The objective, for tables W = (w_cm, w_me), prior W0 and the events that pass the confidence
// gate (weight 1 each, or their confidence with weight_by_confidence):
//
//   J(W) = sum over events  -log P_W(report | cause)                      (data term)
//        + prior_strength * sum over rows r of w_cm and w_me  KL(W_r || W0_r)   (anchor)
//
// with every row on the probability simplex and the entries outside the graph's support (its
// structural zeros) exactly zero. For a known cause c (or a cause belief b, with c summed out):
//
//   mode m reported, no effect            -log (b w_cm)[m]
//   mode m and effect e reported          -log (b w_cm)[m] - log w_me[m, e]
//   effect e reported, no mode            -log (b w_cm w_me)[e]
//   nothing reported                      no term (a "normal" event carries no information here)
//
// With the diagnostic noise model (mode_accuracy or effect_accuracy below 1) a report is right with
// probability a and otherwise uniform over all |M| modes (|E| effects), exactly as
// semantics::DiagnosticModel draws them; each probability P above becomes a P + (1 - a) / |M|
// (likewise for effects). See NoiseModel for the case where both are reported.
//
// prior_strength counts pseudo-events per row: the data term is a sum over events, so the data
// dominates as it grows, and a row no event informs stays at the prior. The paper writes the same
// objective mean-normalized, L = mean CE + lambda_kl * KL; multiplying by the number n of events in
// the data term gives prior_strength = lambda_kl * n, which is what setting lambda_kl does.
#pragma once

#include <optional>
#include <string>
#include <string_view>

namespace fmea::solvers {

// Which events the data term uses.
struct EventGating {
  // Events with confidence >= tau_conf are used, the others only counted (the paper's
  // 1[q > tau_conf]; ">=" so that tau_conf = 0 uses every event).
  double tau_conf = 0.5;
  // Weight each used event by its confidence instead of 1.
  bool weight_by_confidence = false;

  bool operator==(const EventGating&) const = default;
  // False, with the reason in *error, if tau_conf is not in [0, 1].
  bool is_valid(std::string* error) const;
};

enum class CalibrationBackend {
  kCeres,  // Ceres GradientProblem, BFGS (LBFGS above 200 entries) on per-row softmax logits
  kNlopt,  // NLopt, see NloptAlgorithm
};

enum class NloptAlgorithm {
  kLbfgs,  // NLOPT_LD_LBFGS on per-row softmax logits, as Ceres
  kSlsqp,  // NLOPT_LD_SLSQP on the entries themselves, bounds [0, 1] and one equality per row:
           // a different parameterization, so a real cross-check; slow on large coupled blocks
};

// How blocks of coupled rows (see calibrator.hpp) are solved.
enum class CoupledSolve {
  // One joint minimization over all rows of the block: the exact optimum in one solve.
  kJoint,
  // Expectation-maximization: the coupled terms are replaced by their expected counts at the
  // current tables (the E-step), which makes every row separate (the M-step, one solve per row);
  // each step decreases the objective and the fixed points are its stationary points. An
  // iteration costs one pass over the coupled terms, so with many distinct cause beliefs it is
  // far cheaper than a joint solve; the online calibrator does one per update.
  kEm,
};

// How the noise model treats an event that reports both a mode m and an effect e.
enum class NoiseModel {
  // The true mode is summed out: P = sum_m' (b w_cm)[m'] K_M(m | m') (a_e w_me[m', e] + (1-a_e)/|E|)
  // with K_M(m | m') = a_m [m = m'] + (1 - a_m)/|M|. This is the likelihood of the diagnostic
  // model, so noisy reports do not bias w_me; it couples each cause row with the w_me rows.
  kMarginal,
  // The reported mode is taken as the true one for the effect term:
  // P = (a_m (b w_cm)[m] + (1-a_m)/|M|) (a_e w_me[m, e] + (1-a_e)/|E|). Rows stay separable (fast),
  // but effects of misreported modes are credited to the wrong w_me row.
  kFactorized,
};

std::string_view to_string(CalibrationBackend backend);   // "ceres", "nlopt"
std::string_view to_string(NloptAlgorithm algorithm);     // "lbfgs", "slsqp"
std::string_view to_string(NoiseModel model);             // "marginal", "factorized"
std::string_view to_string(CoupledSolve solve);           // "joint", "em"
// Parse the names above; throw std::invalid_argument naming the accepted ones.
CalibrationBackend parse_calibration_backend(std::string_view name);
NloptAlgorithm parse_nlopt_algorithm(std::string_view name);
NoiseModel parse_noise_model(std::string_view name);
CoupledSolve parse_coupled_solve(std::string_view name);

struct CalibrationOptions {
  // ---- The problem ----------------------------------------------------------------------------

  // Anchoring weight in pseudo-events per row (>= 0). 0 gives the maximum-likelihood tables.
  double prior_strength = 20.0;
  // The paper's mean-normalized weight (lambda_kl = 0.05 there). When set, it replaces
  // prior_strength by lambda_kl * n, n = total weight of the events in the data term.
  std::optional<double> lambda_kl;
  // Prior entries on the support below this are raised to it (and the row renormalized) for the
  // anchor only, so that a declared link with p = 0 has a finite penalty and data can revive it.
  // In (0, 0.01].
  double prior_floor = 1e-6;

  EventGating gating;

  // Diagnostic noise model: probability that a reported mode (effect) is the true one, in (0, 1].
  // 1 turns the model off. This is the accuracy of the reports that pass the confidence gate.
  double mode_accuracy = 1.0;
  double effect_accuracy = 1.0;
  NoiseModel noise_model = NoiseModel::kMarginal;
  // When the used events carry audits (semantics::Event::confirmed_mode / confirmed_effect), the
  // accuracy of each kind of report that has audits is estimated from them (solvers/accuracy.hpp)
  // and replaces mode_accuracy / effect_accuracy; the report says which were estimated. false:
  // the two fields always (what giving an accuracy means).
  bool accuracy_from_audits = true;

  // Bounded step (the paper's clipped updates): no entry ends farther than max_step from the
  // starting tables. Each row moves from its start toward its optimum, scaled down if needed, so it
  // stays on the simplex and keeps its structural zeros. 0: unbounded.
  double max_step = 0.0;

  // ---- The solvers ----------------------------------------------------------------------------

  CalibrationBackend backend = CalibrationBackend::kCeres;
  NloptAlgorithm nlopt_algorithm = NloptAlgorithm::kLbfgs;
  CoupledSolve coupled_solve = CoupledSolve::kJoint;
  // kEm: at most this many EM iterations per call (>= 1); it stops earlier at a stationary point.
  int max_em_iterations = 1000;
  // The objective separates into independent blocks of rows (one row each when causes are known
  // and modes reported); each block is one solve. Per block: at most this many iterations (Ceres
  // LBFGS iterations; NLopt counts objective evaluations and gets 4x as many), >= 1.
  int max_iterations = 500;
  // Stop when the largest gradient component, in logits, of the block objective divided by the
  // block's weight is below this. > 0. A block's weight is the total weight of its data terms
  // (an event reporting mode and effect has one on w_cm and one on w_me) plus prior_strength per
  // free row, so these tolerances are per event.
  double gradient_tolerance = 1e-10;
  // Stop when an iteration decreases the objective by less than this relative amount. > 0.
  double function_tolerance = 1e-15;
  // A block has converged (CalibrationReport::converged) when the largest gradient component, in
  // logits, of its objective divided by its weight is at most this; entries are then within
  // about this much of the optimum. EM iterates until it holds; a backend that stops short of it
  // is restarted from where it stopped, twice at most. > 0.
  double stationarity_tolerance = 1e-8;

  // ---- The report -----------------------------------------------------------------------------

  // Entries with |calibrated - prior| above this are listed as moved (>= 0).
  double moved_threshold = 0.05;

  // False, with what is wrong (option name, value, what is expected) in *error.
  bool is_valid(std::string* error) const;
};

}  // namespace fmea::solvers
