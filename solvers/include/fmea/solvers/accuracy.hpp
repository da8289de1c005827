// The diagnostic's accuracy, estimated from audited events.
//
// The calibration's noise model (calibration_options.hpp) needs the probability a that a
// reported mode (effect) that passes the confidence gate is the true one. The reports alone do
// not tell it in general: for a P(E|M) with every link, the likelihood depends on the tables
// only through a w_me + (1 - a)/|E|, which is another valid w_me for any a, so a and the table
// trade exactly (docs/RESULTS.md, "On the documented path"). An audit does: an event whose true
// mode and effect were confirmed (semantics::Event::confirmed_mode / confirmed_effect) says
// whether its report was right. Under the noise model a report agrees with the truth with
// probability p = a + (1 - a)/K (K labels: a wrong report is uniform, the true label included),
// so from n audited reports of which k agree
//
//   a_hat = (p - 1/K) / (1 - 1/K),  sd = sqrt(p (1 - p) / n) / (1 - 1/K),  p = (k + 1/2)/(n + 1)
//
// clipped to [kMinimumAccuracy, 1]: p rather than k/n keeps a_hat below 1 when every audit
// agrees, where the noise model's likelihood is smooth (at a = 1 a report onto a missing link
// becomes impossible) and there is still an uncertainty; the 95% interval is Wilson's for the
// agreement rate mapped to a.
// Only events that pass the gate count (the accuracy is that of the reports the data term uses).
#pragma once

#include "fmea/solvers/calibration_options.hpp"
#include "fmea/solvers/event_statistics.hpp"

#include <cstddef>

namespace fmea::solvers {

inline constexpr double kMinimumAccuracy = 0.01;

struct AccuracyEstimate {
  // True: estimated from `audited` audits; false: `value` is the options' mode_accuracy /
  // effect_accuracy, `given` (CalibrationOptions::accuracy_from_audits false) or assumed (no
  // audit of this kind in the log).
  bool estimated = false;
  bool given = false;
  double value = 1.0;
  double sd = 0.0;                  // 0 when not estimated
  double lower = 1.0, upper = 1.0;  // the 95% interval (= value when not estimated)
  std::size_t audited = 0, agreeing = 0;
};

struct DiagnosticAccuracy {
  AccuracyEstimate mode, effect;
};

// From `audited` audits of reports over `num_labels` labels of which `agreeing` agreed; when
// audited == 0, not estimated and `assumed` kept. Throws std::invalid_argument if agreeing >
// audited, num_labels < 1 or assumed is outside (0, 1].
AccuracyEstimate estimate_accuracy(std::size_t audited, std::size_t agreeing, int num_labels,
                                   double assumed);

// Both accuracies from the statistics' audits, the options' values assumed where there are none.
DiagnosticAccuracy estimate_accuracy(const EventStatistics& statistics,
                                     const CalibrationOptions& options);

// The options with the estimated accuracies in mode_accuracy / effect_accuracy (where estimated).
CalibrationOptions with_accuracy(CalibrationOptions options, const DiagnosticAccuracy& accuracy);

}  // namespace fmea::solvers
