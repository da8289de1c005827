// The online calibrator: the replay buffer, bounded warm-started updates, and convergence of
// repeated updates to the offline optimum (known causes and cause beliefs).
#include "fmea/solvers/online_calibrator.hpp"

#include "solvers_test_util.hpp"

#include <gtest/gtest.h>

#include <string>
#include <vector>

namespace fmea::solvers {
namespace {

using semantics::DiagnosticModel;
using semantics::Event;
using semantics::Tables;

class Online : public ::testing::TestWithParam<std::string> {
 protected:
  void SetUp() override { scenario_ = testing::make_scenario(GetParam()); }
  testing::Scenario scenario_;
};

TEST_P(Online, TheBufferHoldsTheMostRecentEvents) {
  OnlineCalibratorOptions o;
  o.buffer_capacity = 1000;
  OnlineCalibrator calibrator(scenario_.prior, o);
  DiagnosticModel d;
  d.mode_observed = 0.7;
  auto events = semantics::simulate_events(scenario_.truth, 3000, 1, d);
  const auto beliefs = testing::belief_events(scenario_.truth, 500, 2, 0.6, d, 5);
  events.insert(events.begin() + 1200, beliefs.begin(), beliefs.end());
  for (std::size_t i = 0; i < events.size(); i += 256) {
    calibrator.add(std::vector<Event>(events.begin() + static_cast<long>(i),
                                      events.begin() + static_cast<long>(std::min(i + 256, events.size()))));
  }
  EXPECT_EQ(calibrator.size(), 1000u);
  EXPECT_EQ(calibrator.capacity(), 1000u);
  EXPECT_EQ(calibrator.total_added(), events.size());
  const EventStatistics last = aggregate(std::vector<Event>(events.end() - 1000, events.end()),
                                         scenario_.prior.schema, o.calibration.gating);
  const EventStatistics& s = calibrator.statistics();
  EXPECT_EQ(s.num_events(), last.num_events());
  EXPECT_EQ(s.num_gated_out(), last.num_gated_out());
  EXPECT_EQ(s.num_belief_events(), last.num_belief_events());
  for (int c = 0; c < scenario_.prior.num_causes(); ++c) {
    for (int m = -1; m < scenario_.prior.num_modes(); ++m) {
      for (int e = -1; e < scenario_.prior.num_effects(); ++e) {
        EXPECT_EQ(s.count(c, m, e), last.count(c, m, e));
      }
    }
  }
  EXPECT_EQ(calibrator.buffered_events(), std::vector<Event>(events.end() - 1000, events.end()));
  calibrator.clear();
  EXPECT_EQ(calibrator.size(), 0u);
  EXPECT_TRUE(calibrator.buffered_events().empty());
  EXPECT_EQ(calibrator.statistics().num_events(), 0u);
  calibrator.add(events[0]);
  EXPECT_EQ(calibrator.buffered_events(), std::vector<Event>{events[0]});
}

TEST_P(Online, EachUpdateMovesAtMostMaxStepFromTheCurrentTables) {
  OnlineCalibrator calibrator(scenario_.prior);
  const double max_step = calibrator.options().calibration.max_step;
  const auto events = semantics::simulate_events(scenario_.truth, 20000, 3, DiagnosticModel{});
  for (int k = 0; k < 10; ++k) {
    calibrator.add(std::vector<Event>(events.begin() + 256 * k, events.begin() + 256 * (k + 1)));
    const Tables before = calibrator.tables();
    const CalibrationReport r = calibrator.update();
    EXPECT_LE(testing::max_abs_difference(r.tables, before), max_step + 1e-15);
    EXPECT_LE(r.max_change_from_start, max_step + 1e-15);
    EXPECT_EQ(testing::max_abs_difference(r.tables, calibrator.tables()), 0.0);
    EXPECT_EQ(r.tables.check(1e-12), "");
  }
  EXPECT_GT(testing::max_abs_difference(calibrator.tables(), scenario_.prior), 0.0);
}

TEST_P(Online, RepeatedUpdatesOnAFixedBufferReachTheOfflineOptimum) {
  DiagnosticModel d;
  d.mode_observed = 0.9;  // effects without modes couple rows: EM steps accumulate across updates
  for (bool beliefs : {false, true}) {
    // Belief patterns of 30 causes make an EM step cost milliseconds and take ~1000 updates to
    // converge; the 30x20x10 shape checks known causes here (its beliefs are checked offline).
    if (beliefs && GetParam() == "random_30x20x10") continue;
    const auto events = beliefs ? testing::belief_events(scenario_.truth, 8000, 4, 0.7, d, 30)
                                : semantics::simulate_events(scenario_.truth, 8000, 4, d);
    OnlineCalibrator calibrator(scenario_.prior);
    calibrator.add(events);
    CalibrationReport r;
    int updates = 0;
    do {
      r = calibrator.update();
    } while (!(r.converged && r.max_change_from_start < 1e-12) && ++updates < 3000);
    CalibrationOptions offline = calibrator.options().calibration;
    offline.max_step = 0.0;
    offline.coupled_solve = CoupledSolve::kJoint;
    const CalibrationReport optimum = Calibrator(offline).calibrate(scenario_.prior, events);
    ASSERT_TRUE(optimum.converged) << optimum.termination;
    EXPECT_TRUE(r.converged) << (beliefs ? "beliefs: " : "") << r.termination;
    // Both stop at stationarity_tolerance (1e-8 per event in logits): entries agree to ~1e-6.
    EXPECT_LE(testing::max_abs_difference(calibrator.tables(), optimum.tables), 1e-5)
        << (beliefs ? "beliefs" : "known causes") << " after " << updates << " updates";
  }
}

TEST_P(Online, AnEmptyBufferPullsTheTablesBackTowardThePrior) {
  OnlineCalibrator calibrator(scenario_.prior, scenario_.truth, OnlineCalibratorOptions{});
  const double before = testing::max_abs_difference(calibrator.tables(), scenario_.prior);
  const CalibrationReport r = calibrator.update();
  EXPECT_TRUE(r.converged);
  EXPECT_NEAR(testing::max_abs_difference(calibrator.tables(), scenario_.prior),
              std::max(0.0, before - calibrator.options().calibration.max_step), 1e-12);
}

INSTANTIATE_TEST_SUITE_P(Shapes, Online, ::testing::ValuesIn(testing::scenario_names()),
                         [](const auto& info) { return info.param; });

TEST(OnlinePaper, StreamingEventsFromThePaperWorldCorrectsThePrior) {
  const Tables truth = testing::paper_true();
  const Tables prior = testing::paper_misspecified();
  OnlineCalibrator calibrator(prior);
  calibrator.set_reference(truth);
  const auto events = semantics::simulate_events(truth, 256 * 150, 5, DiagnosticModel{});
  double first = 0.0, last = 0.0;
  for (int k = 0; k < 150; ++k) {
    calibrator.add(std::vector<Event>(events.begin() + 256 * k, events.begin() + 256 * (k + 1)));
    const CalibrationReport r = calibrator.update();
    ASSERT_TRUE(r.to_reference.has_value());
    (k == 0 ? first : last) = r.to_reference->max_abs;
  }
  // The prior is 0.5 off at worst; one update can close at most max_step of it.
  EXPECT_LT(first, 0.5);
  EXPECT_GE(first, 0.5 - calibrator.options().calibration.max_step - 1e-12);
  // 38,400 events, 6,400 per cause: the same tolerance as the offline scenario with 20,000.
  EXPECT_LE(last, 0.05);
}

TEST(OnlineInputs, RejectsBadOptionsTablesAndEvents) {
  const Tables prior = testing::paper_misspecified();
  OnlineCalibratorOptions o;
  o.buffer_capacity = 0;
  try {
    OnlineCalibrator calibrator(prior, o);
    ADD_FAILURE() << "accepted a buffer of 0 events";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("buffer_capacity = 0"), std::string::npos) << e.what();
  }
  o = OnlineCalibratorOptions{};
  o.calibration.max_step = -1.0;
  EXPECT_THROW(OnlineCalibrator(prior, o), std::invalid_argument);

  OnlineCalibrator calibrator(prior);
  Event bad;
  bad.cause = 99;
  EXPECT_THROW(calibrator.add(bad), std::invalid_argument);
  Event good;
  good.cause = 0;
  good.mode = 0;
  EXPECT_THROW(calibrator.add(std::vector<Event>{good, good, bad}), std::invalid_argument);
  EXPECT_EQ(calibrator.size(), 0u);
  EXPECT_EQ(calibrator.total_added(), 0u);
  EXPECT_THROW(calibrator.set_tables(testing::random_tables(2, 2, 2, 1, 1.0)),
               std::invalid_argument);
  EXPECT_THROW(calibrator.set_reference(testing::random_tables(2, 2, 2, 1, 1.0)),
               std::invalid_argument);
}

}  // namespace
}  // namespace fmea::solvers
