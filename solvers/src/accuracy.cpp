#include "fmea/solvers/accuracy.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace fmea::solvers {

namespace {

constexpr double kZ95 = 1.959963984540054;

// Accuracy from an agreement probability.
double from_agreement(double p, int k) {
  const double chance = 1.0 / k;
  return std::clamp((p - chance) / (1.0 - chance), kMinimumAccuracy, 1.0);
}

}  // namespace

AccuracyEstimate estimate_accuracy(std::size_t audited, std::size_t agreeing, int num_labels,
                                   double assumed) {
  if (agreeing > audited) {
    throw std::invalid_argument("estimate_accuracy: " + std::to_string(agreeing) +
                                " agreeing of " + std::to_string(audited) + " audited");
  }
  if (num_labels < 1) throw std::invalid_argument("estimate_accuracy: no label");
  if (!(assumed > 0.0 && assumed <= 1.0)) {
    throw std::invalid_argument("estimate_accuracy: assumed accuracy " + std::to_string(assumed) +
                                ", expected (0, 1]");
  }
  AccuracyEstimate e;
  e.audited = audited;
  e.agreeing = agreeing;
  if (audited == 0 || num_labels == 1) {  // one label: every report is right, nothing to learn
    e.value = e.lower = e.upper = num_labels == 1 ? 1.0 : assumed;
    e.estimated = audited > 0;
    return e;
  }
  const double n = static_cast<double>(audited);
  const double k = static_cast<double>(agreeing);
  const double scale = 1.0 - 1.0 / num_labels;
  e.estimated = true;
  // (k + 1/2) / (n + 1), not k / n: inside (0, 1) even when every audit agrees, where the
  // noise model's likelihood is smooth and has an uncertainty (at a = 1 a report onto a missing
  // link becomes impossible, so the objective is not smooth there).
  const double p = (k + 0.5) / (n + 1.0);
  e.value = from_agreement(p, num_labels);
  e.sd = std::sqrt(p * (1.0 - p) / n) / scale;
  // Wilson's interval for p.
  const double centre = (k + kZ95 * kZ95 / 2.0) / (n + kZ95 * kZ95);
  const double half = kZ95 * std::sqrt(k * (n - k) / n + kZ95 * kZ95 / 4.0) / (n + kZ95 * kZ95);
  e.lower = from_agreement(centre - half, num_labels);
  e.upper = from_agreement(centre + half, num_labels);
  return e;
}

DiagnosticAccuracy estimate_accuracy(const EventStatistics& s, const CalibrationOptions& o) {
  const auto& a = s.audits();
  return {estimate_accuracy(a.modes, a.modes_agreeing, s.num_modes(), o.mode_accuracy),
          estimate_accuracy(a.effects, a.effects_agreeing, s.num_effects(), o.effect_accuracy)};
}

CalibrationOptions with_accuracy(CalibrationOptions options, const DiagnosticAccuracy& accuracy) {
  if (accuracy.mode.estimated) options.mode_accuracy = accuracy.mode.value;
  if (accuracy.effect.estimated) options.effect_accuracy = accuracy.effect.value;
  return options;
}

}  // namespace fmea::solvers
