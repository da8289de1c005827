// How accurate the reports that pass the confidence gate are, for events drawn by a
// semantics::DiagnosticModel: the values to give CalibrationOptions::mode_accuracy and
// effect_accuracy so that the noise model matches what the gate lets through.
//
// A report is wrong with probability (1 - accuracy)(1 - 1/|M|) before the gate; its confidence is
// drawn from the "wrong" range when the mode or the effect is wrong, so the gate lets a fraction
// p_wrong of such events through and a fraction p_right of the others. Among the events that pass,
// the mode is then wrong with probability (1 - a)(1 - 1/|M|) for
//   a = 1 - (1 - mode_accuracy) p_wrong / P(pass),
// and likewise for effects. (The gate correlates mode and effect errors a little; the noise model
// treats them as independent.)
#pragma once

#include "fmea/semantics/events.hpp"

namespace fmea::solvers {

struct GatedAccuracy {
  double mode_accuracy = 1.0;
  double effect_accuracy = 1.0;
  double pass_rate = 0.0;  // fraction of events with confidence >= tau_conf
};

// Throws std::invalid_argument if the model is invalid, a count is < 1, or tau_conf is outside
// [0, 1]. When no event passes the gate the accuracies are 1 and pass_rate 0.
GatedAccuracy gated_report_accuracy(const semantics::DiagnosticModel& diagnostic, int num_modes,
                                    int num_effects, double tau_conf);

}  // namespace fmea::solvers
