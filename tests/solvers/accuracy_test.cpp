// The diagnostic's accuracy from audited events (solvers/accuracy.hpp): the estimator, the audit
// counts of EventStatistics, the calibrator's use of it, and the intervals that carry its
// uncertainty.
#include "fmea/solvers/accuracy.hpp"

#include "fmea/semantics/events.hpp"
#include "fmea/semantics/presets.hpp"
#include "fmea/solvers/calibrator.hpp"
#include "fmea/solvers/diagnostic_noise.hpp"
#include "fmea/solvers/intervals.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>
#include <vector>

namespace fmea::solvers {
namespace {

using semantics::DiagnosticModel;
using semantics::Event;
using semantics::Tables;

Tables preset(const char* name) { return semantics::tables_from_graph(semantics::load_preset(name)); }

TEST(EstimateAccuracy, InvertsTheAgreementRate) {
  // 1000 audited reports over 5 labels, 982 agreeing: p = 982.5 / 1001, a = (p - 1/5) / (4/5).
  const AccuracyEstimate e = estimate_accuracy(1000, 982, 5, 1.0);
  const double p = 982.5 / 1001.0;
  EXPECT_TRUE(e.estimated);
  EXPECT_NEAR(e.value, (p - 0.2) / 0.8, 1e-12);
  EXPECT_NEAR(e.sd, std::sqrt(p * (1 - p) / 1000) / 0.8, 1e-12);
  EXPECT_LT(e.lower, e.value);
  EXPECT_GT(e.upper, e.value);
  EXPECT_EQ(e.audited, 1000u);
  EXPECT_EQ(e.agreeing, 982u);
  // Every audit agreeing: below 1, with an uncertainty.
  const AccuracyEstimate all = estimate_accuracy(200, 200, 4, 1.0);
  EXPECT_LT(all.value, 1.0);
  EXPECT_GT(all.value, 0.99);
  EXPECT_GT(all.sd, 0.0);
  EXPECT_DOUBLE_EQ(all.upper, 1.0);
  // Agreement at chance or below: the smallest accuracy.
  EXPECT_DOUBLE_EQ(estimate_accuracy(100, 10, 5, 1.0).value, kMinimumAccuracy);
  // No audit: the assumption, marked as such.
  const AccuracyEstimate none = estimate_accuracy(0, 0, 5, 0.9);
  EXPECT_FALSE(none.estimated);
  EXPECT_DOUBLE_EQ(none.value, 0.9);
  EXPECT_DOUBLE_EQ(none.sd, 0.0);
  EXPECT_THROW(estimate_accuracy(5, 6, 5, 1.0), std::invalid_argument);
  EXPECT_THROW(estimate_accuracy(5, 5, 0, 1.0), std::invalid_argument);
  EXPECT_THROW(estimate_accuracy(5, 5, 5, 0.0), std::invalid_argument);
}

TEST(EventStatistics, CountsTheAuditsOfUsedEventsAndRemovesThem) {
  const Tables t = preset("paper-true");
  EventStatistics s(t.schema);
  Event e;
  e.cause = 0;
  e.mode = 1;
  e.effect = 2;
  e.confirmed_mode = 1;    // agrees
  e.confirmed_effect = 3;  // does not
  s.add(e);
  Event gated = e;
  gated.confidence = 0.1;  // below the gate: not counted
  s.add(gated);
  Event no_effect = e;
  no_effect.effect = -1;  // an audited effect without a reported one: not an effect audit
  s.add(no_effect);
  EXPECT_EQ(s.audits().modes, 2u);
  EXPECT_EQ(s.audits().modes_agreeing, 2u);
  EXPECT_EQ(s.audits().effects, 1u);
  EXPECT_EQ(s.audits().effects_agreeing, 0u);
  s.remove(e);
  EXPECT_EQ(s.audits().modes, 1u);
  EXPECT_EQ(s.audits().effects, 0u);
  Event bad = e;
  bad.confirmed_mode = 99;
  EXPECT_THROW(s.add(bad), std::invalid_argument);
}

// A log of a diagnostic that is right 80% of the time (before the gate), 20% of it audited: the
// calibrator estimates the gated accuracy within its uncertainty, and the tables come closer to
// the truth than when the reports are taken as right.
TEST(Calibrator, EstimatesTheAccuracyFromAudits) {
  const Tables truth = preset("paper-true");
  const Tables prior = preset("paper-misspecified");
  DiagnosticModel d;
  d.mode_accuracy = d.effect_accuracy = 0.8;
  d.audit_fraction = 0.2;
  const auto events = semantics::simulate_events(truth, 20000, 7, d);
  const GatedAccuracy gated =
      gated_report_accuracy(d, truth.num_modes(), truth.num_effects(), 0.5);
  Calibrator calibrator;
  const CalibrationReport r = calibrator.calibrate(prior, events, &truth);
  ASSERT_TRUE(r.accuracy.mode.estimated);
  ASSERT_TRUE(r.accuracy.effect.estimated);
  EXPECT_NEAR(r.accuracy.mode.value, gated.mode_accuracy, 4 * r.accuracy.mode.sd);
  EXPECT_NEAR(r.accuracy.effect.value, gated.effect_accuracy, 4 * r.accuracy.effect.sd);
  EXPECT_GT(r.accuracy.mode.audited, 2000u);

  CalibrationOptions taken_as_right;
  taken_as_right.accuracy_from_audits = false;
  const CalibrationReport plain = Calibrator(taken_as_right).calibrate(prior, events, &truth);
  EXPECT_FALSE(plain.accuracy.mode.estimated);
  EXPECT_TRUE(plain.accuracy.mode.given);
  EXPECT_DOUBLE_EQ(plain.accuracy.mode.value, 1.0);
  EXPECT_LT(r.to_reference->max_abs, plain.to_reference->max_abs);

  // No audits in the log: nothing estimated, the options' accuracy assumed.
  DiagnosticModel unaudited = d;
  unaudited.audit_fraction = 0.0;
  const CalibrationReport none =
      calibrator.calibrate(prior, semantics::simulate_events(truth, 2000, 7, unaudited));
  EXPECT_FALSE(none.accuracy.mode.estimated);
  EXPECT_FALSE(none.accuracy.mode.given);
  EXPECT_DOUBLE_EQ(none.accuracy.effect.value, 1.0);
}

// The accuracy's uncertainty widens the intervals of the table that trades with it: P(E|M) with
// the effect accuracy, for the paper's dense tables; with nothing estimated they are unchanged.
TEST(Intervals, CarryTheEstimatedAccuracysUncertainty) {
  const Tables truth = preset("paper-true");
  const Tables prior = preset("paper-misspecified");
  DiagnosticModel d;
  d.audit_fraction = 0.05;
  const auto events = semantics::simulate_events(truth, 20000, 3, d);
  CalibrationOptions options;
  const CalibrationReport r = Calibrator(options).calibrate(prior, events);
  ASSERT_TRUE(r.converged);
  const EventStatistics stats = aggregate(events, prior.schema, options.gating);
  const CalibrationOptions used = with_accuracy(options, r.accuracy);
  const EntryIntervals known = calibration_intervals(r.tables, prior, stats, used, 0.95);
  const EntryIntervals carried =
      calibration_intervals(r.tables, prior, stats, options, 0.95, &r.accuracy);
  double known_me = 0.0, carried_me = 0.0;
  for (int m = 0; m < truth.num_modes(); ++m) {
    for (int e = 0; e < truth.num_effects(); ++e) {
      known_me += known.me_sd(m, e);
      carried_me += carried.me_sd(m, e);
      EXPECT_GE(carried.me_sd(m, e), known.me_sd(m, e) * (1 - 1e-9)) << m << ", " << e;
    }
  }
  // 5% of 20,000 events audited: the accuracy's sd is about 0.004, which widens P(E|M)'s
  // intervals by 0-6% (measured: 1.9% in all), and P(M|C)'s less.
  EXPECT_GT(carried_me, 1.01 * known_me) << "the effect accuracy's uncertainty must show";
  DiagnosticAccuracy nothing;  // nothing estimated: the same as the accuracies known
  const EntryIntervals same =
      calibration_intervals(r.tables, prior, stats, used, 0.95, &nothing);
  EXPECT_TRUE(same.me_sd.isApprox(known.me_sd));
  EXPECT_TRUE(same.cm_sd.isApprox(known.cm_sd));
}

}  // namespace
}  // namespace fmea::solvers
