// The calibration objective J of calibration_options.hpp, evaluated at given tables: the function
// the Calibrator minimizes, for checking a result (its value, its gradient, the KKT conditions).
#pragma once

#include "fmea/semantics/tables.hpp"
#include "fmea/solvers/calibration_options.hpp"
#include "fmea/solvers/event_statistics.hpp"

#include <cstddef>

namespace fmea::solvers {

struct ObjectiveValue {
  double total = 0.0;   // data + anchor
  double data = 0.0;    // sum over used events of -log P(report | cause)
  double anchor = 0.0;  // prior_strength * sum over rows of KL(W_row || W0_row)
};

// Everything about the data term that does not depend on the tables.
struct DataSummary {
  double prior_strength = 0.0;     // effective (lambda_kl * data_weight when lambda_kl is set)
  double data_weight = 0.0;        // total weight of the events in the data term
  std::size_t events_in_data = 0;  // their number
  // Used events with probability 0 under every table on the support (e.g. a mode reported for a
  // cause with no link to it and no noise model): left out of the data term, counted here.
  std::size_t events_impossible = 0;
};

// J at `tables` with anchor `prior` (same schema and support; the anchor is floored as in
// options.prior_floor). If grad_w_cm / grad_w_me are given they receive dJ/dW as dense matrices,
// zero outside the support (the tables taken as free matrices; the KKT conditions on the simplex
// are that, within each row, the gradient is the same on every entry above zero). Throws
// std::invalid_argument if the shapes or gating of the arguments do not match.
ObjectiveValue evaluate_objective(const semantics::Tables& tables, const semantics::Tables& prior,
                                  const EventStatistics& statistics,
                                  const CalibrationOptions& options,
                                  semantics::Matrix* grad_w_cm = nullptr,
                                  semantics::Matrix* grad_w_me = nullptr,
                                  DataSummary* summary = nullptr);

}  // namespace fmea::solvers
