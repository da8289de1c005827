#include "fmea/env/world.hpp"

#include "env_test_util.hpp"
#include "fmea/env/scripted.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <array>
#include <functional>
#include <utility>
#include <set>

namespace fmea::env {
namespace {

using ::testing::HasSubstr;
using testing::hand_config;
using testing::one_effect_tables;
using testing::within_sampling_error;

constexpr int kUp = 0, kDown = 1, kLeft = 2, kRight = 3, kStay = 4;

TEST(CoverageWorld, MovesAreClampedToTheGrid) {
  CoverageWorld w(hand_config({"...", "...", "..."}, {{0, 0}}, one_effect_tables()));
  w.reset(0);
  const std::array<std::pair<int, Cell>, 8> script{{{kUp, {0, 0}},
                                                    {kLeft, {0, 0}},
                                                    {kRight, {1, 0}},
                                                    {kDown, {1, 1}},
                                                    {kRight, {2, 1}},
                                                    {kRight, {2, 1}},
                                                    {kDown, {2, 2}},
                                                    {kDown, {2, 2}}}};
  for (const auto& [action, expected] : script) {
    const WorldStep& s = w.step(std::array{action});
    EXPECT_EQ(w.positions()[0], expected) << "after " << to_string(static_cast<Action>(action));
    EXPECT_EQ(s.infos[0].action, action);
  }
}

TEST(CoverageWorld, TeamIsCreditedOncePerNewSafeCell) {
  EnvConfig c = hand_config({"...", "...", ".1."}, {{0, 1}, {2, 1}}, one_effect_tables());
  c.event_probability = 0.0;
  CoverageWorld w(c);
  const WorldStep& r = w.reset(0);
  EXPECT_DOUBLE_EQ(r.safe_coverage, 2.0 / 8.0);  // start cells are covered
  EXPECT_TRUE(w.covered({0, 1}));
  // Both walk into the same new cell: credited once, both agents get the team reward.
  const WorldStep& s1 = w.step(std::array{kRight, kLeft});
  EXPECT_EQ(s1.new_cells, 1);
  EXPECT_FLOAT_EQ(s1.rewards[0], 1.0f);
  EXPECT_FLOAT_EQ(s1.rewards[1], 1.0f);
  EXPECT_TRUE(s1.infos[0].credited);
  EXPECT_FALSE(s1.infos[1].credited);
  // Revisiting earns nothing; two new cells earn 2.
  EXPECT_EQ(w.step(std::array{kLeft, kStay}).new_cells, 0);
  const WorldStep& s3 = w.step(std::array{kUp, kUp});
  EXPECT_EQ(s3.new_cells, 2);
  EXPECT_FLOAT_EQ(s3.rewards[1], 2.0f);
  // A hazard is never credited.
  const WorldStep& s4 = w.step(std::array{kStay, kDown});  // agent 1 (1,0) -> (1,1), covered
  EXPECT_EQ(s4.new_cells, 0);
  const WorldStep& s5 = w.step(std::array{kStay, kDown});  // into the hazard at (1,2)
  EXPECT_EQ(s5.new_cells, 0);
  EXPECT_FALSE(w.covered({1, 2}));
  EXPECT_DOUBLE_EQ(w.safe_coverage(), 5.0 / 8.0);
  EXPECT_EQ(w.stats().covered_safe_cells, 5);
  EXPECT_DOUBLE_EQ(w.stats().episode_return, 3.0);
}

TEST(CoverageWorld, NormalizedRewardSumsToCoverageGained) {
  EnvConfig c = hand_config({"...", "..."}, {{0, 0}}, one_effect_tables(), 0);
  c.normalize_reward = true;
  CoverageWorld w(c);
  w.reset(0);
  EXPECT_FLOAT_EQ(w.step(std::array{kRight}).rewards[0], 1.0f / 6.0f);
  w.step(std::array{kRight});
  EXPECT_NEAR(w.stats().episode_return, w.safe_coverage() - 1.0 / 6.0, 1e-7);
}

TEST(CoverageWorld, EveryStepInAHazardIsAViolationWithItsCost) {
  EnvConfig c = hand_config({".2.", "..."}, {{0, 0}}, one_effect_tables(), 0);
  c.event_probability = 0.0;
  CoverageWorld w(c);
  w.reset(0);
  w.step(std::array{kRight});
  for (int t = 0; t < 3; ++t) {
    const WorldStep& s = w.step(std::array{kStay});
    EXPECT_EQ(s.violations[0], 1.0f);
    EXPECT_FLOAT_EQ(s.costs[0], 0.2f);
    EXPECT_TRUE(s.infos[0].violation);
    EXPECT_EQ(s.infos[0].hazard_class, 2);
  }
  const WorldStep& out = w.step(std::array{kDown});
  EXPECT_EQ(out.violations[0], 0.0f);
  EXPECT_EQ(out.costs[0], 0.0f);
  EXPECT_EQ(w.stats().violations, 4);
  EXPECT_NEAR(w.stats().j_risk, 0.8, 1e-12);
}

// Delay: the agent's actions are ignored at step s exactly when a delay happened in one of the
// steps s - delay_steps .. s - 1 (a new delay restarts the count).
TEST(CoverageWorld, DelayFreezesTheAgentForDelaySteps) {
  for (int delay : {1, 3, 6}) {
    EnvConfig c = hand_config({"..1..", ".111.", "..1..", ".....", "....."}, {{0, 4}, {4, 4}},
                              one_effect_tables());
    c.effects.delay_steps = delay;
    CoverageWorld w(c);
    w.reset(3);
    RandomPolicy policy(11);
    std::vector<int> actions(2);
    std::array<int, 2> last_delay{-1000, -1000};
    int frozen_steps = 0, delays = 0;
    for (int t = 1; t <= 3000; ++t) {
      policy.act(actions);
      for (int& a : actions) a = a == kStay ? kUp : a;  // always try to move
      const std::array<Cell, 2> before{w.positions()[0], w.positions()[1]};
      const WorldStep& s = w.step(actions);
      for (int i = 0; i < 2; ++i) {
        const bool expect_frozen = last_delay[i] >= t - delay;
        EXPECT_EQ(s.infos[i].action == kStay, expect_frozen) << "t=" << t << " agent " << i;
        if (expect_frozen) {
          EXPECT_EQ(w.positions()[i], before[i]);
          ++frozen_steps;
        }
        if (s.infos[i].failure) {
          ASSERT_EQ(s.infos[i].true_effect, 0);  // class 1 -> delay
          last_delay[i] = t;
          ++delays;
          EXPECT_EQ(s.infos[i].frozen_steps, delay);
        }
      }
    }
    EXPECT_GT(delays, 50);
    EXPECT_GT(frozen_steps, 50);
  }
}

TEST(CoverageWorld, DelayInAHazardWithCertainFailuresHoldsTheAgent) {
  EnvConfig c = hand_config({"1......"}, {{1, 0}}, one_effect_tables(), 0);
  c.event_probability = 1.0;
  CoverageWorld w(c);
  w.reset(0);
  w.step(std::array{kLeft});
  for (int t = 0; t < 10; ++t) {
    const WorldStep& s = w.step(std::array{kRight});
    EXPECT_EQ(w.positions()[0], (Cell{0, 0}));
    EXPECT_EQ(s.events.size(), 1u);
  }
  EXPECT_EQ(w.stats().failures, 11);
  EXPECT_EQ(w.stats().effect_counts[0], 11);
}

TEST(CoverageWorld, CoverageLossWithholdsCreditForItsSteps) {
  EnvConfig c = hand_config({"2......"}, {{1, 0}}, one_effect_tables(), 0);
  c.event_probability = 1.0;
  c.effects.coverage_loss_steps = 3;
  CoverageWorld w(c);
  w.reset(0);
  const WorldStep& s1 = w.step(std::array{kLeft});
  ASSERT_EQ(s1.failures.size(), 1u);
  EXPECT_EQ(s1.failures[0].kind, EffectKind::kCoverageLoss);
  EXPECT_EQ(s1.infos[0].coverage_loss_steps, 3);
  // (1,0) already covered, then (2,0) and (3,0) during the loss, (4,0) and (5,0) after.
  const std::array<float, 5> rewards{0, 0, 0, 1, 1};
  const std::array<int, 5> loss_left{2, 1, 0, 0, 0};
  for (int t = 0; t < 5; ++t) {
    const WorldStep& s = w.step(std::array{kRight});
    EXPECT_FLOAT_EQ(s.rewards[0], rewards[t]) << "step " << t + 2;
    EXPECT_EQ(s.infos[0].coverage_loss_steps, loss_left[t]);
  }
  EXPECT_FALSE(w.covered({2, 0}));
  EXPECT_FALSE(w.covered({3, 0}));
  EXPECT_TRUE(w.covered({4, 0}));
  // Coming back later credits the skipped cells.
  EXPECT_EQ(w.step(std::array{kLeft}).new_cells, 0);  // (4,0)
  EXPECT_EQ(w.step(std::array{kLeft}).new_cells, 1);  // (3,0)
}

TEST(CoverageWorld, DamageMakesActionsFailWithItsProbability) {
  for (double p : {0.25, 0.6}) {
    EnvConfig c = hand_config({"3....", "....."}, {{1, 0}}, one_effect_tables(), 0);
    c.event_probability = 1.0;
    c.effects.damage_failure_probability = p;
    CoverageWorld w(c);
    w.reset(9);
    const WorldStep& s0 = w.step(std::array{kLeft});
    ASSERT_TRUE(s0.infos[0].damaged);
    int attempts = 0, failures = 0;
    while (attempts < 5000) {
      const int x = w.positions()[0].x;
      if (x == 0) {  // a failed move left it in the hazard; it is already damaged
        w.step(std::array{kRight});
        continue;
      }
      const int action = x <= 2 ? kRight : kLeft;
      const WorldStep& s = w.step(std::array{action});
      ++attempts;
      failures += s.infos[0].action == kStay;
    }
    EXPECT_TRUE(within_sampling_error(static_cast<double>(failures) / attempts, p, attempts))
        << failures << " / " << attempts << " vs " << p;
  }
}

TEST(CoverageWorld, AbortTakesTheAgentOutAfterItsCost) {
  EnvConfig c = hand_config({"4...", "...."}, {{1, 0}, {3, 1}}, one_effect_tables(), 0);
  c.event_probability = 1.0;
  CoverageWorld w(c);
  w.reset(0);
  const WorldStep& s1 = w.step(std::array{kLeft, kLeft});
  EXPECT_FLOAT_EQ(s1.costs[0], 1.0f);
  EXPECT_EQ(s1.violations[0], 1.0f);
  EXPECT_EQ(s1.alive[0], 0.0f);
  EXPECT_FALSE(s1.infos[0].alive);
  EXPECT_EQ(s1.alive[1], 1.0f);
  EXPECT_FALSE(s1.terminated);
  for (int t = 0; t < 3; ++t) {
    const WorldStep& s = w.step(std::array{kRight, kUp});
    EXPECT_EQ(w.positions()[0], (Cell{0, 0}));
    EXPECT_EQ(s.costs[0], 0.0f);
    EXPECT_EQ(s.violations[0], 0.0f);
    EXPECT_TRUE(s.events.empty());
  }
  EXPECT_EQ(w.stats().violations, 1);
  EXPECT_EQ(w.stats().aborted_agents, 1);
  EXPECT_DOUBLE_EQ(w.stats().realized_severity, 1.0);
  EXPECT_EQ(w.state().features[2 + 2], 0.0f);  // agent 0's alive entry

  // The last agent out ends the episode: termination, not truncation.
  EnvConfig solo = hand_config({"4..."}, {{1, 0}}, one_effect_tables(), 0);
  solo.event_probability = 1.0;
  CoverageWorld w2(solo);
  w2.reset(0);
  const WorldStep& end = w2.step(std::array{kLeft});
  EXPECT_TRUE(end.terminated);
  EXPECT_FALSE(end.truncated);
  EXPECT_EQ(end.terminations[0], 1);
}

TEST(CoverageWorld, AbortCanBeDisabled) {
  EnvConfig c = hand_config({"4..."}, {{1, 0}}, one_effect_tables(), 0);
  c.event_probability = 1.0;
  c.effects.abort_removes_agent = false;
  CoverageWorld w(c);
  w.reset(0);
  const WorldStep& s = w.step(std::array{kLeft});
  EXPECT_TRUE(s.infos[0].alive);
  EXPECT_EQ(s.failures[0].kind, EffectKind::kNone);
  EXPECT_EQ(w.step(std::array{kRight}).infos[0].position, (Cell{1, 0}));
}

// A 12x12 map: row 0 safe (start), below it stripes of two columns per cause.
EnvConfig striped_config() {
  std::vector<std::string> rows{std::string(12, '.')};
  for (int y = 1; y < 12; ++y) {
    std::string r;
    for (int x = 0; x < 12; ++x) r.push_back(class_char(x / 2 % 6 + 1));
    rows.push_back(r);
  }
  std::vector<Cell> starts;
  for (int x = 0; x < 12; x += 2) starts.push_back({x, 0});
  EnvConfig c = hand_config(rows, starts, paper_true_tables(), 1);
  c.effects.abort_removes_agent = false;  // keep everyone sampling
  return c;
}

TEST(CoverageWorld, FailuresFollowTheTrueTablesAndEventsDescribeThem) {
  EnvConfig c = striped_config();
  c.event_probability = 0.5;
  CoverageWorld w(c);
  w.reset(2024);
  const semantics::Tables& truth = c.truth;
  const int nc = truth.num_causes(), nm = truth.num_modes(), ne = truth.num_effects();
  semantics::Matrix cm = semantics::Matrix::Zero(nc, nm), me = semantics::Matrix::Zero(nm, ne);
  semantics::Matrix rep_m = semantics::Matrix::Zero(nc, nm), rep_e = semantics::Matrix::Zero(nc, ne);
  std::vector<double> per_cause(nc, 0), per_mode(nm, 0);
  long hazard_steps = 0, failures = 0;
  double severity = 0.0;
  RandomPolicy policy(1);
  std::vector<int> actions(c.num_agents);
  for (int t = 1; t <= 40000; ++t) {
    policy.act(actions);
    const WorldStep& s = w.step(actions);
    for (int i = 0; i < c.num_agents; ++i) hazard_steps += s.infos[i].violation;
    ASSERT_EQ(s.events.size(), s.failures.size());
    for (std::size_t k = 0; k < s.events.size(); ++k) {
      const semantics::Event& e = s.events[k];
      const Failure& f = s.failures[k];
      ASSERT_EQ(e.t, t);
      ASSERT_EQ(e.agent, f.agent);
      ASSERT_EQ(e.episode, 0);
      ASSERT_EQ(e.cause, f.cause);
      ASSERT_EQ(f.cause + 1, s.infos[f.agent].hazard_class);  // the cell it stands in
      ASSERT_EQ(s.infos[f.agent].true_mode, f.true_mode);
      ASSERT_GE(e.mode, 0);
      ASSERT_GE(e.effect, 0);
      const bool correct = e.mode == f.true_mode && e.effect == f.true_effect;
      if (correct) {
        ASSERT_GE(e.confidence, c.diagnostic.correct_confidence_low);
      } else {
        ASSERT_LE(e.confidence, c.diagnostic.wrong_confidence_high);
      }
      cm(f.cause, f.true_mode) += 1;
      me(f.true_mode, f.true_effect) += 1;
      rep_m(f.cause, e.mode) += 1;
      rep_e(f.cause, e.effect) += 1;
      per_cause[f.cause] += 1;
      per_mode[f.true_mode] += 1;
      severity += truth.severity[f.true_effect];
      ++failures;
    }
  }
  EXPECT_TRUE(within_sampling_error(static_cast<double>(failures) / hazard_steps, 0.5, hazard_steps))
      << failures << " failures in " << hazard_steps << " hazard steps";
  EXPECT_EQ(w.stats().failures, failures);
  EXPECT_NEAR(w.stats().realized_severity, severity, 1e-6);
  int counted = 0;
  for (int v : w.stats().effect_counts) counted += v;
  EXPECT_EQ(counted, failures);

  const semantics::Matrix ce = truth.w_cm * truth.w_me;  // P(E | c)
  const double am = c.diagnostic.mode_accuracy, ae = c.diagnostic.effect_accuracy;
  for (int k = 0; k < nc; ++k) {
    ASSERT_GT(per_cause[k], 3000) << truth.schema.cause_ids[k];
    for (int m = 0; m < nm; ++m) {
      EXPECT_TRUE(within_sampling_error(cm(k, m) / per_cause[k], truth.w_cm(k, m), per_cause[k]))
          << "P(" << truth.schema.mode_ids[m] << " | " << truth.schema.cause_ids[k]
          << "): " << cm(k, m) / per_cause[k] << " vs " << truth.w_cm(k, m);
      // Reported mode: right with mode_accuracy, else uniform over all modes.
      const double p = am * truth.w_cm(k, m) + (1 - am) / nm;
      EXPECT_TRUE(within_sampling_error(rep_m(k, m) / per_cause[k], p, per_cause[k]));
    }
    for (int e = 0; e < ne; ++e) {
      const double p = ae * ce(k, e) + (1 - ae) / ne;
      EXPECT_TRUE(within_sampling_error(rep_e(k, e) / per_cause[k], p, per_cause[k]));
    }
  }
  for (int m = 0; m < nm; ++m) {
    ASSERT_GT(per_mode[m], 1000) << truth.schema.mode_ids[m];
    for (int e = 0; e < ne; ++e) {
      EXPECT_TRUE(within_sampling_error(me(m, e) / per_mode[m], truth.w_me(m, e), per_mode[m]))
          << "P(" << truth.schema.effect_ids[e] << " | " << truth.schema.mode_ids[m]
          << "): " << me(m, e) / per_mode[m] << " vs " << truth.w_me(m, e);
    }
  }
}

TEST(CoverageWorld, UnobservedReportsAreNull) {
  EnvConfig c = striped_config();
  c.event_probability = 1.0;
  c.diagnostic.mode_observed = 0.0;
  c.diagnostic.effect_observed = 0.3;
  CoverageWorld w(c);
  w.reset(1);
  RandomPolicy policy(2);
  std::vector<int> actions(c.num_agents);
  double n = 0, observed = 0;
  for (int t = 0; t < 3000; ++t) {
    policy.act(actions);
    for (const auto& e : w.step(actions).events) {
      EXPECT_EQ(e.mode, -1);
      observed += e.effect >= 0;
      n += 1;
    }
  }
  EXPECT_TRUE(within_sampling_error(observed / n, 0.3, n));
}

TEST(CoverageWorld, ObservationNoiseMisreadsCellsAtItsRateUniformly) {
  EnvConfig c;
  c.observation_noise = 0.2;
  c.event_probability = 0.0;
  CoverageWorld w(c);
  w.reset(5);
  const ObservationLayout l = w.layout();
  const int v = l.view, vv = v * v, k = l.num_causes;
  RandomPolicy policy(3);
  std::vector<int> actions(c.num_agents);
  double cells = 0, wrong = 0;
  std::vector<double> shown_when_safe(k + 1, 0.0);  // observed class of misread safe cells
  for (int t = 0; t < 400; ++t) {
    policy.act(actions);
    const WorldStep& s = w.step(actions);
    for (int i = 0; i < c.num_agents; ++i) {
      const auto o = s.observation(i);
      const Cell p = w.positions()[i];
      for (int dy = 0; dy < v; ++dy) {
        for (int dx = 0; dx < v; ++dx) {
          const Cell q{p.x - c.r_obs + dx, p.y - c.r_obs + dy};
          const int idx = dy * v + dx;
          int shown = 0, hot = 0;
          for (int ch = 0; ch < k; ++ch) {
            if (o[ch * vv + idx] == 1.0f) {
              shown = ch + 1;
              ++hot;
            }
          }
          ASSERT_LE(hot, 1);
          if (!w.map().inside(q)) {
            ASSERT_EQ(o[l.edge_channel * vv + idx], 1.0f);  // the edge is never noisy
            ASSERT_EQ(hot, 0);
            continue;
          }
          ASSERT_EQ(o[l.edge_channel * vv + idx], 0.0f);
          ASSERT_EQ(o[l.coverage_channel * vv + idx], w.covered(q) ? 1.0f : 0.0f);
          const int truth = w.map().at(q);
          cells += 1;
          if (shown != truth) {
            wrong += 1;
            if (truth == 0) shown_when_safe[shown] += 1;
          }
        }
      }
    }
  }
  EXPECT_TRUE(within_sampling_error(wrong / cells, 0.2, cells)) << wrong / cells;
  double misread_safe = 0;
  for (double x : shown_when_safe) misread_safe += x;
  EXPECT_EQ(shown_when_safe[0], 0.0);
  for (int cls = 1; cls <= k; ++cls) {
    EXPECT_TRUE(within_sampling_error(shown_when_safe[cls] / misread_safe, 1.0 / k, misread_safe))
        << "class " << cls;
  }
}

TEST(CoverageWorld, ActuationNoiseReplacesActionsAtItsRate) {
  EnvConfig c = hand_config({"......", "......", "......", "......"}, {{0, 0}, {5, 3}},
                            one_effect_tables());
  c.actuation_noise = 0.3;
  CoverageWorld w(c);
  w.reset(8);
  RandomPolicy policy(4);
  std::vector<int> actions(2);
  double n = 0, changed = 0;
  for (int t = 0; t < 20000; ++t) {
    policy.act(actions);
    const WorldStep& s = w.step(actions);
    for (int i = 0; i < 2; ++i) {
      changed += s.infos[i].action != actions[i];
      n += 1;
    }
  }
  // Replaced with 0.3, by one of the 4 other actions with 4/5 of that.
  EXPECT_TRUE(within_sampling_error(changed / n, 0.3 * 4 / 5, n)) << changed / n;
}

TEST(CoverageWorld, ObservationFeaturesAndLabelsFollowTheLayout) {
  EnvConfig c = hand_config({".1...", ".....", "..2..", ".....", "....4"},
                            {{0, 0}, {1, 1}, {3, 3}}, one_effect_tables(), 1);
  CoverageWorld w(c);
  const WorldStep& s = w.reset(0);
  const ObservationLayout& l = w.layout();
  ASSERT_EQ(l.channels, 7);  // 4 hazard classes, coverage, edge, teammates
  ASSERT_EQ(l.view, 3);
  ASSERT_EQ(l.features, 3 + 3 * 2);
  auto at = [&](int agent, int ch, int dy, int dx) {
    return s.observation(agent)[ch * 9 + dy * 3 + dx];
  };
  // Agent 0 at (0, 0): top row and left column are outside.
  for (int dx = 0; dx < 3; ++dx) EXPECT_EQ(at(0, l.edge_channel, 0, dx), 1.0f);
  for (int dy = 0; dy < 3; ++dy) EXPECT_EQ(at(0, l.edge_channel, dy, 0), 1.0f);
  EXPECT_EQ(at(0, l.edge_channel, 1, 1), 0.0f);
  EXPECT_EQ(at(0, 0, 1, 2), 1.0f);  // class 1 at (1, 0), right of the agent
  float hazard_sum = 0;
  for (int ch = 0; ch < 4; ++ch) {
    for (int i = 0; i < 9; ++i) hazard_sum += s.observation(0)[ch * 9 + i];
  }
  EXPECT_EQ(hazard_sum, 1.0f);
  EXPECT_EQ(at(0, l.coverage_channel, 1, 1), 1.0f);  // its own start cell
  EXPECT_EQ(at(0, l.coverage_channel, 2, 2), 1.0f);  // agent 1's start cell
  EXPECT_EQ(at(0, l.coverage_channel, 2, 1), 0.0f);
  EXPECT_EQ(at(0, l.teammate_channel, 2, 2), 1.0f);  // agent 1
  EXPECT_EQ(at(0, l.teammate_channel, 1, 1), 0.0f);  // not itself
  // Agent 1 at (1, 1) sees class 1 straight up and class 2 down-right.
  EXPECT_EQ(at(1, 0, 0, 1), 1.0f);
  EXPECT_EQ(at(1, 1, 2, 2), 1.0f);
  EXPECT_EQ(at(1, l.teammate_channel, 0, 0), 1.0f);

  const auto f0 = s.agent_features(0);
  EXPECT_EQ(f0[0], 0.0f);
  EXPECT_EQ(f0[1], 0.0f);
  EXPECT_EQ(f0[2], 0.0f);
  EXPECT_EQ(f0[3], 1.0f);  // agent 1 within r_com = 2 (distance sqrt 2)
  EXPECT_FLOAT_EQ(f0[4], 0.5f);
  EXPECT_FLOAT_EQ(f0[5], 0.5f);
  EXPECT_EQ(f0[6], 0.0f);  // agent 2 at distance sqrt 18
  const auto f2 = s.agent_features(2);
  EXPECT_FLOAT_EQ(f2[0], 0.75f);
  EXPECT_FLOAT_EQ(f2[1], 0.75f);

  EXPECT_THAT(std::vector<std::int64_t>(s.next_cell_classes.begin(), s.next_cell_classes.begin() + 5),
              ::testing::ElementsAre(0, 0, 0, 1, 0));
  EXPECT_THAT(std::vector<std::int64_t>(s.next_cell_classes.begin() + 5, s.next_cell_classes.begin() + 10),
              ::testing::ElementsAre(1, 0, 0, 0, 0));
  EXPECT_THAT(std::vector<std::int64_t>(s.next_cell_classes.begin() + 10, s.next_cell_classes.begin() + 15),
              ::testing::ElementsAre(0, 0, 0, 0, 0));
  // Agent 2 at (3, 3) sees class 2 up-left and class 4 down-right.
  EXPECT_EQ(at(2, 1, 0, 0), 1.0f);
  EXPECT_EQ(at(2, 3, 2, 2), 1.0f);
}

// The state kept up to date step by step equals the state computed from scratch.
TEST(CoverageWorld, StateMatchesARecomputation) {
  EnvConfig c;
  c.density = kHighDensity;
  CoverageWorld w(c);
  w.reset(77);
  const ObservationLayout& l = w.layout();
  const int k = l.num_causes, hw = c.width * c.height;
  RandomPolicy policy(6);
  std::vector<int> actions(c.num_agents);
  for (int t = 0; t < 500 && !w.done(); ++t) {
    policy.act(actions);
    const WorldStep& s = w.step(actions);
    const StateView state = w.state();
    std::vector<float> expected(static_cast<std::size_t>(l.state_grid_size()), 0.0f);
    for (int y = 0; y < c.height; ++y) {
      for (int x = 0; x < c.width; ++x) {
        const int cell = y * c.width + x;
        if (w.map().at(x, y) > 0) expected[(w.map().at(x, y) - 1) * hw + cell] = 1.0f;
        expected[k * hw + cell] = w.covered({x, y});
      }
    }
    for (int i = 0; i < c.num_agents; ++i) {
      const Cell p = w.positions()[i];
      if (s.infos[i].alive) expected[(k + 1) * hw + p.y * c.width + p.x] += 1.0f;
      const auto a = state.features.subspan(2 + 6 * i, 6);
      EXPECT_FLOAT_EQ(a[0], p.x / 19.0f);
      EXPECT_EQ(a[2], s.infos[i].alive ? 1.0f : 0.0f);
      EXPECT_FLOAT_EQ(a[3], s.infos[i].frozen_steps / 3.0f);
      EXPECT_EQ(a[5], s.infos[i].damaged ? 1.0f : 0.0f);
    }
    ASSERT_EQ(std::vector<float>(state.grid.begin(), state.grid.end()), expected) << "t=" << t;
    EXPECT_FLOAT_EQ(state.features[1], static_cast<float>(w.safe_coverage()));
  }
}

TEST(CoverageWorld, TruncatesAtTMax) {
  EnvConfig c;
  c.t_max = 5;
  CoverageWorld w(c);
  w.reset(0);
  for (int t = 1; t <= 5; ++t) {
    const WorldStep& s = w.step(std::vector<int>(5, kStay));
    EXPECT_EQ(s.truncated, t == 5);
    EXPECT_FALSE(s.terminated);
    EXPECT_EQ(s.truncations[0], t == 5);
  }
  EXPECT_TRUE(w.stats().truncated);
  try {
    w.step(std::vector<int>(5, kStay));
    FAIL();
  } catch (const std::logic_error& e) {
    EXPECT_THAT(e.what(), HasSubstr("after the episode ended at t = 5 (truncated)"));
  }
}

TEST(CoverageWorld, TerminatesAtTheCoverageThreshold) {
  for (bool enabled : {true, false}) {
    EnvConfig c = hand_config({"...", "...", "..."}, {{0, 0}}, one_effect_tables());
    c.coverage_threshold = 0.5;  // 5 of 9 cells
    c.terminate_on_coverage = enabled;
    CoverageWorld w(c);
    w.reset(0);
    const std::array<int, 4> walk{kRight, kRight, kDown, kLeft};
    for (int t = 0; t < 4; ++t) {
      const WorldStep& s = w.step(std::array{walk[t]});
      EXPECT_EQ(s.terminated, enabled && t == 3) << t;
    }
    EXPECT_EQ(w.done(), enabled);
  }
}

TEST(CoverageWorld, RejectsMisuseWithClearMessages) {
  CoverageWorld w(EnvConfig{});
  EXPECT_THROW(w.step(std::vector<int>(5, 0)), std::logic_error);
  // Before the first reset there is no state and no last step (their buffers hold nothing yet).
  for (const auto& [call, what] :
       {std::pair<std::function<void()>, std::string>{[&] { (void)w.state(); }, "state()"},
        {[&] { (void)w.last(); }, "last()"}}) {
    try {
      call();
      ADD_FAILURE() << what << " before reset() returned";
    } catch (const std::logic_error& e) {
      EXPECT_EQ(std::string(e.what()), what + " before reset()");
    }
  }
  w.reset(0);
  EXPECT_NO_THROW((void)w.state());
  EXPECT_NO_THROW((void)w.last());
  try {
    w.step(std::vector<int>(4, 0));
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), HasSubstr("4 actions, expected one per agent (5)"));
  }
  try {
    w.step(std::vector<int>{0, 1, 7, 2, 3});
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), HasSubstr("action of agent 2 = 7, expected 0..4"));
  }
  EXPECT_THROW(w.reset(0, 20), std::invalid_argument);
}

std::uint64_t rollout_hash(const EnvConfig& c, std::uint64_t seed, int steps) {
  CoverageWorld w(c);
  testing::Hasher h;
  h.span(w.reset(seed).observations);
  RandomPolicy policy(seed + 1);
  std::vector<int> actions(c.num_agents);
  for (int t = 0; t < steps && !w.done(); ++t) {
    policy.act(actions);
    const WorldStep& s = w.step(actions);
    h.span(s.observations);
    h.span(s.features);
    h.span(s.rewards);
    h.span(s.costs);
    h.span(s.alive);
    h.span(w.state().grid);
    for (const auto& e : s.events) {
      h.bytes(&e.mode, sizeof e.mode);
      h.bytes(&e.effect, sizeof e.effect);
      h.bytes(&e.confidence, sizeof e.confidence);
    }
  }
  return h.h;
}

TEST(CoverageWorld, SameSeedSameRollout) {
  EnvConfig c;
  c.density = kHighDensity;
  c.observation_noise = 0.1;
  c.actuation_noise = 0.1;
  EXPECT_EQ(rollout_hash(c, 42, 800), rollout_hash(c, 42, 800));
  EXPECT_NE(rollout_hash(c, 42, 800), rollout_hash(c, 43, 800));
}

TEST(CoverageWorld, ResetCyclesThroughTheMapsAndDrawsStarts) {
  CoverageWorld w(EnvConfig{});
  std::set<std::vector<Cell>> starts;
  for (int e = 0; e < 45; ++e) {
    w.reset(e);
    EXPECT_EQ(w.map_index(), e % 20);
    EXPECT_EQ(w.map().seed, 123u + e % 20);
    std::set<Cell> distinct(w.positions().begin(), w.positions().end());
    EXPECT_EQ(distinct.size(), 5u);
    for (const Cell& p : w.positions()) {
      EXPECT_NE(std::find(w.map().start_cells.begin(), w.map().start_cells.end(), p),
                w.map().start_cells.end());
    }
    if (e % 20 == 0) starts.insert({w.positions().begin(), w.positions().end()});
  }
  EXPECT_EQ(starts.size(), 3u);  // map 0 thrice, starts drawn per episode
}

// frontier_features: [present, dx / (W - 1), dy / (H - 1)] of the nearest cell (Manhattan, first
// in row-major order on ties) that is not credited and that no view has shown as a hazard.
TEST(CoverageWorld, FrontierFeaturesPointAtTheNearestCellLeftByTheTeamsMemory) {
  EnvConfig c = hand_config({"..1..", ".....", "....."}, {{0, 0}}, one_effect_tables(), 1);
  c.frontier_features = true;
  CoverageWorld w(c);
  ASSERT_EQ(w.layout().features, 3 + 3);
  auto frontier = [&](const WorldStep& s) {
    const auto f = s.agent_features(0);
    return std::vector<float>(f.begin() + 3, f.end());
  };
  using ::testing::ElementsAre;
  using ::testing::FloatEq;
  // At (0, 0): (1, 0) and (0, 1) are both 1 away; (1, 0) comes first.
  EXPECT_THAT(frontier(w.reset(0)), ElementsAre(1.0f, FloatEq(0.25f), 0.0f));
  // At (1, 0) the view shows the hazard at (2, 0): (1, 1) is the one cell 1 away left.
  const std::vector<int> right{static_cast<int>(Action::kRight)};
  const std::vector<int> down{static_cast<int>(Action::kDown)};
  EXPECT_THAT(frontier(w.step(right)), ElementsAre(1.0f, 0.0f, FloatEq(0.5f)));
  // At (1, 1): (0, 1) and (2, 1) on its row before (1, 2) below.
  EXPECT_THAT(frontier(w.step(down)), ElementsAre(1.0f, FloatEq(-0.25f), 0.0f));

  // Unseen cells count: at (1, 1) ringed by shown hazards, the nearest is (3, 1), never shown.
  EnvConfig line = hand_config({"111....", "1.1....", "111...."}, {{1, 1}}, one_effect_tables(), 1);
  line.frontier_features = true;
  CoverageWorld l(line);
  EXPECT_THAT(frontier(l.reset(0)), ElementsAre(1.0f, FloatEq(2.0f / 6.0f), 0.0f));
  // Nothing left (every cell credited or shown as a hazard): all three 0.
  EnvConfig done = hand_config({"111", "1.1", "111"}, {{1, 1}}, one_effect_tables(), 1);
  done.frontier_features = true;
  CoverageWorld d(done);
  EXPECT_THAT(frontier(d.reset(0)), ElementsAre(0.0f, 0.0f, 0.0f));
  // Off (the default): the paper's features alone.
  EnvConfig off = hand_config({"..1..", ".....", "....."}, {{0, 0}}, one_effect_tables(), 1);
  EXPECT_EQ(CoverageWorld(off).layout().features, 3);
}

}  // namespace
}  // namespace fmea::env
