#include "fmea/solvers/diagnostic_noise.hpp"

#include <algorithm>
#include <stdexcept>
#include <string>

namespace fmea::solvers {
namespace {

// P(X >= tau) for X uniform on [low, high] (a point mass when low == high).
double pass_probability(double low, double high, double tau) {
  if (high <= low) return low >= tau ? 1.0 : 0.0;
  return std::clamp((high - std::max(tau, low)) / (high - low), 0.0, 1.0);
}

}  // namespace

GatedAccuracy gated_report_accuracy(const semantics::DiagnosticModel& d, int num_modes,
                                    int num_effects, double tau_conf) {
  std::string error;
  if (!d.is_valid(&error)) throw std::invalid_argument("diagnostic model: " + error);
  if (num_modes < 1 || num_effects < 1) {
    throw std::invalid_argument("gated_report_accuracy: needs at least one mode and one effect");
  }
  if (!(tau_conf >= 0.0 && tau_conf <= 1.0)) {
    throw std::invalid_argument("gated_report_accuracy: tau_conf = " + std::to_string(tau_conf) +
                                " is outside [0, 1]");
  }
  const double right_mode = d.mode_accuracy + (1.0 - d.mode_accuracy) / num_modes;
  const double right_effect = d.effect_accuracy + (1.0 - d.effect_accuracy) / num_effects;
  const double both_right = right_mode * right_effect;
  const double p_right = pass_probability(d.correct_confidence_low, 1.0, tau_conf);
  const double p_wrong = pass_probability(0.0, d.wrong_confidence_high, tau_conf);
  GatedAccuracy a;
  a.pass_rate = both_right * p_right + (1.0 - both_right) * p_wrong;
  if (a.pass_rate <= 0.0) return a;
  a.mode_accuracy = 1.0 - (1.0 - d.mode_accuracy) * p_wrong / a.pass_rate;
  a.effect_accuracy = 1.0 - (1.0 - d.effect_accuracy) * p_wrong / a.pass_rate;
  return a;
}

}  // namespace fmea::solvers
