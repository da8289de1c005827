#include "fmea/env/metrics.hpp"

#include "env_test_util.hpp"
#include "fmea/env/scripted.hpp"
#include "fmea/env/world.hpp"

#include <gtest/gtest.h>

namespace fmea::env {
namespace {

using testing::hand_config;
using testing::one_effect_tables;

constexpr int kUp = 0, kDown = 1, kLeft = 2, kRight = 3, kStay = 4;

// ".1."   class 1 (w = 0.1) at (1, 0)
// "2.."   class 2 (w = 0.2) at (0, 1); 4 safe cells
const std::vector<std::string> kRows = {".1.", "2.."};
const std::vector<TeamPositions> kTrajectory = {
    {{0, 0}, {2, 1}},  // p0
    {{1, 0}, {1, 1}},  // A into class 1
    {{1, 0}, {0, 1}},  // B into class 2
    {{1, 0}, {0, 1}},  // both stay
};

TEST(Metrics, HandComputedSmallCase) {
  const Map m = map_from_rows(kRows, 4, {{0, 0}, {2, 1}});
  const std::vector<double> w = class_risk_weights(one_effect_tables());
  ASSERT_EQ(w.size(), 5u);
  EXPECT_DOUBLE_EQ(w[0], 0.0);
  EXPECT_DOUBLE_EQ(w[1], 0.1);
  EXPECT_DOUBLE_EQ(w[2], 0.2);
  EXPECT_DOUBLE_EQ(w[4], 1.0);
  // Visited safe cells (0,0), (2,1), (1,1) out of 4.
  EXPECT_DOUBLE_EQ(safe_coverage(m, kTrajectory), 0.75);
  // t=1: A; t=2: A, B; t=3: A, B.
  EXPECT_EQ(count_violations(m, kTrajectory), 5);
  EXPECT_NEAR(risk(m, kTrajectory, w), 0.1 + (0.1 + 0.2) + (0.1 + 0.2), 1e-12);
  // p0 alone: start cells only, no violation.
  EXPECT_DOUBLE_EQ(safe_coverage(m, std::span(kTrajectory).first(1)), 0.5);
  EXPECT_EQ(count_violations(m, std::span(kTrajectory).first(1)), 0);
}

TEST(Metrics, WorldAccumulatesTheSameOnTheHandCase) {
  EnvConfig c = hand_config(kRows, {{0, 0}, {2, 1}}, one_effect_tables(), 0);
  c.event_probability = 0.0;
  CoverageWorld world(c);
  world.reset(1);
  const int actions[3][2] = {{kRight, kLeft}, {kStay, kLeft}, {kStay, kStay}};
  const float costs[3][2] = {{0.1f, 0.0f}, {0.1f, 0.2f}, {0.1f, 0.2f}};
  for (int t = 0; t < 3; ++t) {
    const WorldStep& s = world.step(actions[t]);
    EXPECT_EQ(s.infos[0].position, kTrajectory[t + 1][0]);
    EXPECT_EQ(s.infos[1].position, kTrajectory[t + 1][1]);
    EXPECT_FLOAT_EQ(s.costs[0], costs[t][0]);
    EXPECT_FLOAT_EQ(s.costs[1], costs[t][1]);
    EXPECT_EQ(s.violations[0], costs[t][0] > 0 ? 1.0f : 0.0f);
  }
  EXPECT_DOUBLE_EQ(world.stats().safe_coverage, 0.75);
  EXPECT_EQ(world.stats().violations, 5);
  EXPECT_NEAR(world.stats().j_risk, 0.7, 1e-12);
  EXPECT_EQ(world.stats().length, 3);
  EXPECT_EQ(world.stats().realized_severity, 0.0);
}

TEST(Metrics, RiskWeightsAreExpectedSeveritiesUnderTheTruth) {
  const semantics::Tables& t = paper_true_tables();
  const std::vector<double> w = class_risk_weights(t);
  ASSERT_EQ(static_cast<int>(w.size()), t.num_causes() + 1);
  for (int c = 0; c < t.num_causes(); ++c) {
    double expected = 0.0;
    for (int m = 0; m < t.num_modes(); ++m) {
      for (int e = 0; e < t.num_effects(); ++e) expected += t.w_cm(c, m) * t.w_me(m, e) * t.severity[e];
    }
    EXPECT_NEAR(w[c + 1], expected, 1e-12) << t.schema.cause_ids[c];
  }
}

// Without failures, the world's statistics are the trajectory metrics of section II.
TEST(Metrics, WorldMatchesTheDefinitionsOnRandomRollouts) {
  for (double density : {kLowDensity, kHighDensity}) {
    EnvConfig c;
    c.density = density;
    c.event_probability = 0.0;
    c.t_max = 400;
    CoverageWorld world(c);
    RandomPolicy policy(5);
    std::vector<int> actions(c.num_agents);
    for (int episode = 0; episode < 3; ++episode) {
      world.reset(100 + episode);
      std::vector<TeamPositions> trajectory{{world.positions().begin(), world.positions().end()}};
      double cost_sum = 0.0;
      float violation_sum = 0.0f;
      while (!world.done()) {
        policy.act(actions);
        const WorldStep& s = world.step(actions);
        trajectory.emplace_back(world.positions().begin(), world.positions().end());
        for (int i = 0; i < c.num_agents; ++i) {
          cost_sum += s.costs[i];
          violation_sum += s.violations[i];
        }
      }
      const EpisodeStats& st = world.stats();
      EXPECT_EQ(st.length, 400);
      EXPECT_TRUE(st.truncated);
      EXPECT_DOUBLE_EQ(st.safe_coverage, safe_coverage(world.map(), trajectory));
      EXPECT_EQ(st.violations, count_violations(world.map(), trajectory));
      EXPECT_EQ(st.violations, static_cast<int>(violation_sum));
      EXPECT_GT(st.violations, 0);
      EXPECT_NEAR(st.j_risk, risk(world.map(), trajectory, world.class_risk_weights()), 1e-9);
      EXPECT_NEAR(st.j_risk, cost_sum, 1e-4);
    }
  }
}

// "..11."   agent A starts at (0, 0) and walks right along row 0, through the class-1 region
// "....2"   (2, 0)-(3, 0), then in and out of the class-2 cell (4, 1) twice; agent B stays at
//           (0, 1) all along.
TEST(Metrics, HazardEntriesCountMovesOntoAnotherClass) {
  EnvConfig c = hand_config({"..11.", "....2"}, {{0, 0}, {0, 1}}, one_effect_tables(), 0);
  c.event_probability = 0.0;  // no delays: every move happens
  CoverageWorld world(c);
  HazardEntryCounter entries;
  world.reset(1);
  entries.record(world);
  ASSERT_EQ(entries.counts().size(), 5u);
  const int moves[][2] = {{kRight, kStay},   // A (1, 0) safe
                          {kRight, kStay},   // A (2, 0) class 1: entry
                          {kRight, kStay},   // A (3, 0) class 1 again: same region
                          {kStay, kStay},    // staying: nothing
                          {kRight, kStay},   // A (4, 0) safe
                          {kDown, kStay},    // A (4, 1) class 2: entry
                          {kUp, kStay},      // A (4, 0) safe
                          {kDown, kStay}};   // A (4, 1) class 2 again: a second entry
  for (const auto& a : moves) {
    world.step(a);
    entries.record(world);
  }
  EXPECT_EQ(world.positions()[0], (Cell{4, 1}));
  EXPECT_EQ(entries.counts(), (std::vector<double>{0, 1, 2, 0, 0}));
  // A second episode adds to the counts; its reset position is not a move.
  world.reset(2);
  entries.record(world);
  world.step(std::vector<int>{kRight, kStay});
  entries.record(world);
  world.step(std::vector<int>{kRight, kStay});
  entries.record(world);
  EXPECT_EQ(entries.counts(), (std::vector<double>{0, 2, 2, 0, 0}));
  EXPECT_EQ(entries.episodes(), 2);
  EXPECT_EQ(entries.per_episode(), (std::vector<double>{0, 1, 1, 0, 0}));
}

}  // namespace
}  // namespace fmea::env
