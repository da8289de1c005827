// gated_report_accuracy against the simulated diagnostic it describes.
#include "fmea/solvers/diagnostic_noise.hpp"

#include "solvers_test_util.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace fmea::solvers {
namespace {

using semantics::DiagnosticModel;

struct Case {
  const char* name;
  DiagnosticModel model;
  double tau;
};

TEST(GatedReportAccuracy, MatchesTheFractionOfWrongReportsAmongGatedEvents) {
  const semantics::Tables truth = testing::paper_true();
  DiagnosticModel noisy;
  noisy.mode_accuracy = 0.7;
  noisy.effect_accuracy = 0.6;
  noisy.correct_confidence_low = 0.3;
  noisy.wrong_confidence_high = 0.8;
  const Case cases[] = {{"default", DiagnosticModel{}, 0.5},
                        {"noisy", noisy, 0.4},
                        {"noisy_strict", noisy, 0.75},
                        {"no_gate", noisy, 0.0}};
  const int n = 200000;
  const double nm = truth.num_modes(), ne = truth.num_effects();
  for (const Case& c : cases) {
    std::mt19937_64 rng(42);
    int passed = 0, wrong_mode = 0, wrong_effect = 0;
    for (int i = 0; i < n; ++i) {
      const auto s = semantics::sample_failure(truth, i % truth.num_causes(), c.model, rng);
      if (s.event.confidence < c.tau) continue;
      ++passed;
      wrong_mode += s.event.mode != s.true_mode;
      wrong_effect += s.event.effect != s.true_effect;
    }
    const GatedAccuracy a = gated_report_accuracy(c.model, truth.num_modes(), truth.num_effects(), c.tau);
    // Binomial proportions: 4.5 standard errors.
    auto se = [](double p, double count) { return std::sqrt(p * (1.0 - p) / count); };
    EXPECT_NEAR(passed / static_cast<double>(n), a.pass_rate, 4.5 * se(a.pass_rate, n)) << c.name;
    const double p_mode = (1.0 - a.mode_accuracy) * (1.0 - 1.0 / nm);
    const double p_effect = (1.0 - a.effect_accuracy) * (1.0 - 1.0 / ne);
    EXPECT_NEAR(wrong_mode / static_cast<double>(passed), p_mode, 4.5 * se(p_mode, passed)) << c.name;
    EXPECT_NEAR(wrong_effect / static_cast<double>(passed), p_effect, 4.5 * se(p_effect, passed))
        << c.name;
  }
}

TEST(GatedReportAccuracy, KnownValuesAndBadInputs) {
  // The default diagnostic: 1/6 of the events with a wrong report pass tau_conf = 0.5.
  const GatedAccuracy a = gated_report_accuracy(DiagnosticModel{}, 5, 4, 0.5);
  const double pass = 0.92 * 0.925 + (1.0 - 0.92 * 0.925) / 6.0;
  EXPECT_NEAR(a.pass_rate, pass, 1e-12);
  EXPECT_NEAR(a.mode_accuracy, 1.0 - 0.1 / 6.0 / pass, 1e-12);
  EXPECT_NEAR(a.mode_accuracy, 0.981, 5e-4);
  // Without a gate the reports are as accurate as the diagnostic.
  DiagnosticModel d;
  d.mode_accuracy = 0.7;
  const GatedAccuracy all = gated_report_accuracy(d, 5, 4, 0.0);
  EXPECT_DOUBLE_EQ(all.pass_rate, 1.0);
  EXPECT_DOUBLE_EQ(all.mode_accuracy, 0.7);
  d.mode_accuracy = 2.0;
  EXPECT_THROW(gated_report_accuracy(d, 5, 4, 0.5), std::invalid_argument);
  EXPECT_THROW(gated_report_accuracy(DiagnosticModel{}, 0, 4, 0.5), std::invalid_argument);
  EXPECT_THROW(gated_report_accuracy(DiagnosticModel{}, 5, 4, 1.5), std::invalid_argument);
}

}  // namespace
}  // namespace fmea::solvers
