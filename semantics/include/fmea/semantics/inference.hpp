// Inference over FMEA tables: forward propagation, diagnosis, risk attribution, gradients and the
// classic FMEA worksheet view.
//
// Beliefs are batched: a Matrix with one belief per row (B x |C| for causes). Forward propagation
// is eq. (3)-(4) of the paper:
//   mode_belief   = cause_belief * w_cm          (B x |M|)
//   effect_belief = mode_belief * w_me           (B x |E|)
//   risk          = effect_belief * severity     (B)
#pragma once

#include "fmea/semantics/tables.hpp"

#include <string>
#include <vector>

namespace fmea::semantics {

struct Beliefs {
  Matrix mode_belief;
  Matrix effect_belief;
  Vector risk;
};

// Precomputed products for fast repeated propagation with fixed tables; rebuild after the tables
// change. propagate() allocates nothing when `out` already has the right shape.
class Propagator {
 public:
  explicit Propagator(const Tables& tables);
  void propagate(const Matrix& cause_belief, Beliefs* out) const;
  Beliefs propagate(const Matrix& cause_belief) const;
  // Only the risk: cause_belief * (w_cm * w_me * severity).
  void risk(const Matrix& cause_belief, Vector* out) const;

  const Matrix& w_cm() const { return w_cm_; }
  const Matrix& w_ce() const { return w_ce_; }  // w_cm * w_me
  const Vector& cause_risk() const { return cause_risk_; }

 private:
  Matrix w_cm_, w_ce_;
  Vector cause_risk_;
};

// One-shot forward propagation.
Beliefs forward(const Tables& tables, const Matrix& cause_belief);

// Diagnosis under a cause prior (|C|, non-negative, sums to 1). Each returns a distribution; if the
// observation has probability 0 under the prior and tables, `ok` is false and `posterior` empty.
struct Posterior {
  bool ok = false;
  Vector posterior;
  double evidence = 0.0;  // P(observation) under the prior
};
Posterior cause_given_mode(const Tables& tables, const Vector& cause_prior, int mode);
Posterior cause_given_effect(const Tables& tables, const Vector& cause_prior, int effect);
Posterior mode_given_effect(const Tables& tables, const Vector& cause_prior, int effect);

// Share of the risk carried by each cause -> mode -> effect path under a cause belief:
// contribution = b_c * w_cm[c,m] * w_me[m,e] * s_e, share = contribution / risk.
struct PathAttribution {
  int cause = 0, mode = 0, effect = 0;
  double probability = 0.0;   // b_c * w_cm[c,m] * w_me[m,e]
  double contribution = 0.0;  // probability * s_e
  double share = 0.0;         // contribution / risk (0 when risk is 0)
};
// Paths with non-zero probability, sorted by contribution, largest first.
std::vector<PathAttribution> attribute_risk(const Tables& tables, const Vector& cause_belief);

// d risk / d w_cm and d risk / d w_me summed over the batch (the tables as free matrices; project
// onto the simplex tangent space if needed).
struct RiskGradient {
  Matrix d_w_cm;
  Matrix d_w_me;
};
RiskGradient risk_gradient(const Tables& tables, const Matrix& cause_belief);

// Classic FMEA worksheet: one row per cause -> mode -> effect chain with severity S, occurrence
// O = P(m | c) * P(e | m) (times the cause prior when one is given) and criticality S * O, sorted
// by criticality, largest first. Chains with zero occurrence are left out.
struct FmeaRow {
  int cause = 0, mode = 0, effect = 0;
  double severity = 0.0;
  double occurrence = 0.0;
  double criticality = 0.0;
};
std::vector<FmeaRow> fmea_ranking(const Tables& tables, const Vector* cause_prior = nullptr);

// Aligned text: w_cm, w_me, severity and each cause's expected severity. std::invalid_argument
// for a precision outside 0..17.
std::string format_tables(const Tables& tables, int precision = 3);
// Aligned text of the top `limit` worksheet rows; std::invalid_argument for a row whose indices
// are not these tables' (a ranking of other tables).
std::string format_ranking(const Tables& tables, const std::vector<FmeaRow>& rows,
                           std::size_t limit = 20);

}  // namespace fmea::semantics
