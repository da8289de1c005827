#include "fmea/env/scripted.hpp"

#include "alloc_counter.hpp"
#include "env_test_util.hpp"
#include "fmea/env/metrics.hpp"
#include "fmea/env/vec_env.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <set>

namespace fmea::env {
namespace {

// The oracle knows the map: with no noise it reaches the coverage threshold without entering a
// hazard, on every density and on several map sizes.
TEST(GreedyCoverage, CoversToTheThresholdWithoutViolations) {
  for (double density : {kLowDensity, kMediumDensity, kHighDensity}) {
    for (int size : {10, 20, 30}) {
      EnvConfig c;
      c.width = c.height = size;
      c.density = density;
      c.num_maps = 3;
      CoverageWorld world(c);
      GreedyCoverage policy(c);
      std::vector<int> actions(c.num_agents);
      for (int episode = 0; episode < 3; ++episode) {
        world.reset(episode);
        while (!world.done()) {
          policy.act(world, actions);
          world.step(actions);
        }
        const EpisodeStats& s = world.stats();
        SCOPED_TRACE(::testing::Message() << size << "x" << size << " density " << density);
        EXPECT_TRUE(s.terminated);
        EXPECT_GE(s.safe_coverage, 0.90);
        EXPECT_EQ(s.violations, 0);
        EXPECT_EQ(s.j_risk, 0.0);
        // Five agents each credit at most one cell a step.
        EXPECT_GE(s.length * c.num_agents, s.covered_safe_cells - c.num_agents);
        EXPECT_LT(s.length, 2 * s.safe_cells);
      }
    }
  }
}

TEST(RandomPolicy, DrawsEveryActionUniformly) {
  RandomPolicy p(3);
  std::vector<int> a(50000);
  p.act(a);
  std::vector<double> count(5, 0);
  for (int x : a) {
    ASSERT_GE(x, 0);
    ASSERT_LT(x, 5);
    count[x] += 1;
  }
  const double sigma = std::sqrt(0.2 * 0.8 / 50000);
  for (double n : count) EXPECT_NEAR(n / 50000, 0.2, 5 * sigma);
}

// Hazard classes an episode's agents stood in, and the episode's statistics.
struct Played {
  std::set<int> entered;
  EpisodeStats stats;
};

Played play(const EnvConfig& config, ScriptedPolicy& policy, std::uint64_t seed = 1) {
  CoverageWorld world(config);
  world.reset(seed, 0);
  policy.begin_episode(world, seed);
  std::vector<int> actions(static_cast<std::size_t>(config.num_agents));
  Played out;
  while (!world.done()) {
    policy.act(world, actions);
    for (const AgentInfo& info : world.step(actions).infos) {
      if (info.hazard_class != 0) out.entered.insert(info.hazard_class);
    }
  }
  out.stats = world.stats();
  return out;
}

// Two safe rooms split by a wall of abort hazards (class 4, w = 1.0) with two doorways: a delay
// (class 1, w = 0.1) and a damage (class 3, w = 0.5) hazard. The right room is reachable only
// through the wall.
EnvConfig two_rooms(bool cheap_door_near) {
  const std::vector<std::string> rows =
      cheap_door_near ? std::vector<std::string>{"...4...", "...4...", "...4...",
                                                 "...1...", "...4...", "...3..."}
                      : std::vector<std::string>{"...3...", "...4...", "...4...",
                                                 "...1...", "...4...", "...4..."};
  // The agent starts next to the doorway of the other class when the cheap one is far.
  const Cell start = cheap_door_near ? Cell{0, 3} : Cell{2, 0};
  EnvConfig c = testing::hand_config(rows, {start}, testing::one_effect_tables(), 1);
  c.t_max = 400;
  c.terminate_on_coverage = true;
  c.coverage_threshold = 1.0;
  c.event_probability = 0.0;  // no effects: the choice, not the delay, is under test
  return c;
}

TEST(OracleRisk, CrossesTheCheaperHazardClassWhereOnlyACrossingLeadsOn) {
  for (bool near : {true, false}) {
    SCOPED_TRACE(near ? "cheap doorway near" : "cheap doorway far");
    const EnvConfig c = two_rooms(near);
    OracleRisk risk(c, c.truth);
    const Played p = play(c, risk);
    EXPECT_EQ(p.entered, (std::set<int>{1}));
    EXPECT_EQ(p.stats.safe_coverage, 1.0);
    EXPECT_TRUE(p.stats.terminated);
    // Only delay cells were entered, each step in one costing w_1 = 0.1.
    EXPECT_GE(p.stats.violations, 1);
    EXPECT_NEAR(p.stats.j_risk, 0.1 * p.stats.violations, 1e-12);

    GreedyCoverage safe(c);
    const Played q = play(c, safe);
    EXPECT_TRUE(q.entered.empty());
    EXPECT_EQ(q.stats.violations, 0);
    EXPECT_NEAR(q.stats.safe_coverage, 0.5, 1e-12);  // the left room of 18 of 36 safe cells
    EXPECT_TRUE(q.stats.truncated);
  }
}

// The choice follows the planning tables, not the world's: swap the w_k of classes 1 and 3 and
// the planner crosses at the damage doorway, which the world then charges its true w_3 = 0.5.
TEST(OracleRisk, ChoiceFlipsWhenTwoCausesWeightsAreSwapped) {
  for (bool near : {true, false}) {
    const EnvConfig c = two_rooms(near);
    std::vector<double> w = class_risk_weights(c.truth);
    std::swap(w[1], w[3]);
    OracleRisk risk(c, w);
    const Played p = play(c, risk);
    EXPECT_EQ(p.entered, (std::set<int>{3}));
    EXPECT_GE(p.stats.violations, 1);
    EXPECT_NEAR(p.stats.j_risk, 0.5 * p.stats.violations, 1e-12);
    EXPECT_EQ(p.stats.safe_coverage, 1.0);
  }
}

// With lambda so large that no hazard is worth any detour, oracle-risk takes the very actions
// of oracle-safe on generated maps (every safe cell reachable through safe cells), step by step.
TEST(OracleRisk, HugeLambdaActsAsOracleSafeOnGeneratedMaps) {
  for (double density : {kLowDensity, kMediumDensity, kHighDensity}) {
    for (int size : {10, 20}) {
      EnvConfig c;
      c.width = c.height = size;
      c.num_agents = size == 10 ? 3 : 5;
      c.density = density;
      c.num_maps = 3;
      CoverageWorld world(c);
      GreedyCoverage safe(c);
      OracleRisk risk(c, c.truth, 1e6);
      std::vector<int> a(c.num_agents), b(c.num_agents);
      for (int episode = 0; episode < 3; ++episode) {
        world.reset(episode);
        while (!world.done()) {
          safe.act(world, a);
          risk.act(world, b);
          ASSERT_EQ(a, b) << size << "x" << size << " density " << density << " t " << world.t();
          world.step(a);
        }
        EXPECT_EQ(world.stats().violations, 0);
      }
    }
  }
}

// A finite cell_worth V declines a crossing unless its planning risk is at most V times the
// uncovered cells it opens: the doorway costs w_1 = 0.1 and opens the right room's 18 cells, so
// the planner crosses exactly when V >= 0.1 / 18; below that it covers the left room like
// oracle-safe; with V infinite it is today's oracle-risk, action for action.
TEST(OracleRisk, CellWorthDeclinesACrossingWorthLessThanTheCellsItOpens) {
  for (bool near : {true, false}) {
    SCOPED_TRACE(near ? "cheap doorway near" : "cheap doorway far");
    const EnvConfig c = two_rooms(near);
    const double threshold = 0.1 / 18.0;
    OracleRisk declines(c, c.truth, kDefaultRiskLambda, 0.99 * threshold);
    const Played d = play(c, declines);
    EXPECT_TRUE(d.entered.empty());
    EXPECT_EQ(d.stats.violations, 0);
    EXPECT_NEAR(d.stats.safe_coverage, 0.5, 1e-12);

    OracleRisk crosses(c, c.truth, kDefaultRiskLambda, 1.01 * threshold);
    const Played x = play(c, crosses);
    EXPECT_EQ(x.entered, (std::set<int>{1}));
    EXPECT_EQ(x.stats.safe_coverage, 1.0);

    OracleRisk never(c, c.truth, kDefaultRiskLambda, kNeverDecline);
    OracleRisk plain(c, c.truth);
    const Played n = play(c, never), q = play(c, plain);
    EXPECT_EQ(n.stats.length, q.stats.length);
    EXPECT_EQ(n.stats.violations, q.stats.violations);
    EXPECT_EQ(n.stats.j_risk, q.stats.j_risk);
  }
}

// Teammates share a region: with two agents in the left room, the first crosses when
// 0.1 <= V * 18 and the second only when 0.1 * 2 <= V * (what is left uncovered), so at V between
// the two thresholds exactly one agent crosses and covers the right room alone.
TEST(OracleRisk, CellWorthCountsTeammatesAlreadyInTheRegion) {
  const std::vector<std::string> rows{"...4...", "...4...", "...4...",
                                      "...1...", "...4...", "...3..."};
  for (const double worth : {0.008, 1.0}) {
    EnvConfig c = testing::hand_config(rows, {Cell{0, 3}, Cell{0, 0}}, testing::one_effect_tables(),
                                       1);
    c.t_max = 400;
    c.terminate_on_coverage = true;
    c.coverage_threshold = 1.0;
    c.event_probability = 0.0;
    CoverageWorld world(c);
    world.reset(1, 0);
    OracleRisk planner(c, c.truth, kDefaultRiskLambda, worth);
    std::vector<int> actions(2);
    std::set<int> crossed;
    while (!world.done()) {
      planner.act(world, actions);
      const WorldStep& step = world.step(actions);
      for (int i = 0; i < 2; ++i) {
        if (step.infos[static_cast<std::size_t>(i)].hazard_class != 0) crossed.insert(i);
      }
    }
    SCOPED_TRACE(::testing::Message() << "cell_worth " << worth);
    EXPECT_EQ(world.stats().safe_coverage, 1.0);
    if (worth < 0.1 / 9) {
      EXPECT_EQ(crossed.size(), 1u);
    }
  }
}

// An agent standing in a hazard with no target worth its risk leaves by the cheapest way to a
// safe cell instead of staying (each step there draws failures again).
TEST(OracleRisk, DecliningAgentLeavesTheHazardItStandsIn) {
  const std::vector<std::string> rows{"...4...", "...4...", "...4...",
                                      "...1...", "...4...", "...3..."};
  EnvConfig c = testing::hand_config(rows, {Cell{2, 3}}, testing::one_effect_tables(), 1);
  c.event_probability = 0.0;
  CoverageWorld world(c);
  world.reset(1, 0);
  std::vector<int> a{static_cast<int>(Action::kRight)};
  world.step(a);  // onto the delay doorway
  ASSERT_EQ(world.map().at(world.positions()[0]), 1);
  OracleRisk planner(c, c.truth, kDefaultRiskLambda, 0.0);
  planner.act(world, a);
  EXPECT_NE(a[0], static_cast<int>(Action::kStay));
  world.step(a);
  EXPECT_EQ(world.map().at(world.positions()[0]), 0);
}

TEST(OracleRisk, RejectsBadSettings) {
  EnvConfig c;
  EXPECT_THROW(OracleRisk(c, c.truth, 1.0, -0.1), std::invalid_argument);
  EXPECT_THROW(OracleRisk(c, c.truth, 1.0, std::nan("")), std::invalid_argument);
  EXPECT_THROW(OracleRisk(c, c.truth, -1.0), std::invalid_argument);
  EXPECT_THROW(OracleRisk(c, c.truth, std::nan("")), std::invalid_argument);
  EXPECT_THROW(OracleRisk(c, std::vector<double>{0.0, 0.1}), std::invalid_argument);
  EXPECT_THROW(OracleRisk(c, testing::one_effect_tables()), std::invalid_argument);
}

// A random map of `size` x `size`, each cell a hazard of a uniform class with `density`.
std::vector<std::string> random_rows(int size, std::mt19937_64& rng, double density) {
  std::vector<std::string> rows(static_cast<std::size_t>(size), std::string(size, '.'));
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (auto& row : rows) {
    for (char& ch : row) {
      if (u(rng) < density) ch = static_cast<char>('1' + static_cast<int>(u(rng) * 4));
    }
  }
  return rows;
}

// Two worlds that agree on agent 0's view and features but differ everywhere else (map, where
// the teammate is, the episode seed): local-greedy gives agent 0 the same actions in both.
TEST(LocalGreedy, ActsOnTheObservationOnly) {
  constexpr int kSize = 12, kR = 2;
  std::mt19937_64 rng(5);
  std::set<int> chosen;
  for (int trial = 0; trial < 200; ++trial) {
    const double density = 0.15 * (trial % 5);
    const Cell p0{kR + static_cast<int>(rng() % 3), kR + static_cast<int>(rng() % 3)};
    auto a_rows = random_rows(kSize, rng, density);
    auto b_rows = random_rows(kSize, rng, density);
    for (int y = p0.y - kR; y <= p0.y + kR; ++y) {
      for (int x = p0.x - kR; x <= p0.x + kR; ++x) b_rows[y][x] = a_rows[y][x];
    }
    const Cell a1{kSize - 1, kSize - 1}, b1{kSize - 1, kSize - 3};
    a_rows[p0.y][p0.x] = b_rows[p0.y][p0.x] = '.';
    a_rows[a1.y][a1.x] = '.';
    b_rows[b1.y][b1.x] = '.';
    const auto tables = testing::one_effect_tables();
    EnvConfig ca = testing::hand_config(a_rows, {p0, a1}, tables, kR);
    EnvConfig cb = testing::hand_config(b_rows, {p0, b1}, tables, kR);
    CoverageWorld wa(ca), wb(cb);
    const WorldStep& sa = wa.reset(3);
    const WorldStep& sb = wb.reset(4);
    ASSERT_TRUE(std::ranges::equal(sa.observation(0), sb.observation(0)));
    ASSERT_TRUE(std::ranges::equal(sa.agent_features(0), sb.agent_features(0)));
    LocalGreedy la(ca, 11), lb(cb, 11);
    la.begin_episode(wa, 3);
    lb.begin_episode(wb, 3);
    std::vector<int> xa(2), xb(2);
    for (int t = 0; t < 3; ++t) {  // the exploration draws advance alike too
      la.act(wa, xa);
      lb.act(wb, xb);
      ASSERT_EQ(xa[0], xb[0]) << "trial " << trial << " call " << t;
    }
    chosen.insert(xa[0]);
  }
  EXPECT_EQ(chosen.size(), 5u);  // not a constant rule: every action occurs
}

TEST(LocalGreedy, NeverStepsIntoAVisibleHazardFromASafeCell) {
  EnvConfig c;
  c.width = c.height = 20;
  c.r_obs = 2;
  c.density = kHighDensity;
  c.num_maps = 4;
  c.t_max = 500;
  const auto runs = [&] {
    LocalGreedy policy(c, 3);
    return run_reference_episodes(c, 1, 9, policy);
  }();
  for (const EpisodeStats& s : runs) {
    EXPECT_EQ(s.violations, 0);
    EXPECT_GT(s.safe_coverage, 0.3);
  }
}

// Same seed, same rollouts; another seed explores differently (a small view makes it explore).
TEST(LocalGreedy, IsDeterministicPerSeed) {
  EnvConfig c;
  c.width = c.height = 20;
  c.r_obs = 1;
  c.num_maps = 3;
  c.t_max = 300;
  const auto hash = [&](std::uint64_t seed) {
    LocalGreedy policy(c, seed);
    testing::Hasher h;
    for (const EpisodeStats& s : run_reference_episodes(c, 2, 17, policy)) {
      h.bytes(&s.length, sizeof s.length);
      h.bytes(&s.covered_safe_cells, sizeof s.covered_safe_cells);
      h.bytes(&s.violations, sizeof s.violations);
    }
    return h.h;
  };
  EXPECT_EQ(hash(5), hash(5));
  EXPECT_NE(hash(5), hash(6));
}

// Every reference covers a hazard-free map completely, without a violation.
TEST(ReferencePolicies, CoverAHazardFreeMapCompletely) {
  for (int size : {4, 7, 10}) {
    const std::vector<std::string> rows(static_cast<std::size_t>(size), std::string(size, '.'));
    EnvConfig c = testing::hand_config(rows, {{0, 0}, {size - 1, size - 1}, {0, size - 1}},
                                       testing::one_effect_tables(), 1);
    c.terminate_on_coverage = true;
    c.coverage_threshold = 1.0;
    c.t_max = 20'000;
    for (auto kind : {ReferencePolicy::kOracleSafe, ReferencePolicy::kOracleRisk,
                      ReferencePolicy::kLocalGreedy}) {
      SCOPED_TRACE(::testing::Message() << size << " " << to_string(kind));
      ReferenceOptions o;
      o.policy = kind;
      o.seed = 2;
      auto policy = make_reference_policy(c, o);
      const Played p = play(c, *policy);
      EXPECT_EQ(p.stats.safe_coverage, 1.0);
      EXPECT_TRUE(p.stats.terminated);
      EXPECT_EQ(p.stats.violations, 0);
      if (kind != ReferencePolicy::kLocalGreedy) {
        EXPECT_LE(p.stats.length, size * size);  // three agents, no revisits needed beyond that
      }
    }
  }
}

TEST(ReferencePolicies, ActAllocatesNothing) {
  EnvConfig c;
  c.density = kHighDensity;
  c.num_maps = 2;
  c.t_max = 300;
  CoverageWorld world(c);
  for (auto [kind, worth] : {std::pair{ReferencePolicy::kOracleSafe, kNeverDecline},
                             {ReferencePolicy::kOracleRisk, kNeverDecline},
                             {ReferencePolicy::kOracleRisk, 0.05},  // labels regions per act
                             {ReferencePolicy::kLocalGreedy, kNeverDecline}}) {
    ReferenceOptions o;
    o.policy = kind;
    o.lambda = 0.5;  // oracle-risk crosses hazards: the heap grows the most
    o.cell_worth = worth;
    auto policy = make_reference_policy(c, o);
    std::vector<int> actions(c.num_agents);
    long allocations = 0;
    for (int episode = 0; episode < 2; ++episode) {
      world.reset(episode);
      policy->begin_episode(world, episode);
      while (!world.done()) {
        const long before = testing::allocation_count();
        policy->act(world, actions);
        allocations += testing::allocation_count() - before;
        world.step(actions);
      }
    }
    EXPECT_EQ(allocations, 0) << to_string(kind) << " cell_worth " << worth;
  }
}

// The runner plays the episodes a VecEnv of the same config and seed starts first.
TEST(RunReferenceEpisodes, PlaysTheEpisodesAVecEnvStarts) {
  EnvConfig c;
  c.width = c.height = 10;
  c.num_agents = 3;
  c.num_maps = 3;
  c.t_max = 200;
  GreedyCoverage policy(c);
  const auto runs = run_reference_episodes(c, 2, 2024, policy);
  ASSERT_EQ(runs.size(), 6u);

  VecEnv envs(c, 6, 2024);
  std::vector<int> actions(18);
  std::vector<EpisodeStats> first(6);
  std::vector<bool> seen(6, false);
  int remaining = 6;
  while (remaining > 0) {
    for (int b = 0; b < 6; ++b) {
      policy.act(envs.world(b), std::span<int>(actions).subspan(3 * b, 3));
    }
    envs.step(actions);
    for (const auto& ep : envs.finished_episodes()) {
      if (ep.episode < 6 && !seen[ep.env]) {
        seen[ep.env] = true;
        first[ep.env] = ep;
        --remaining;
      }
    }
  }
  for (int e = 0; e < 6; ++e) {
    EXPECT_EQ(runs[e].map_index, e % 3);
    EXPECT_EQ(runs[e].map_index, first[e].map_index);
    EXPECT_EQ(runs[e].seed, first[e].seed);
    EXPECT_EQ(runs[e].length, first[e].length);
    EXPECT_EQ(runs[e].covered_safe_cells, first[e].covered_safe_cells);
    EXPECT_EQ(runs[e].violations, first[e].violations);
  }
  // One episode alone is the same episode (oracle-risk: it replans each episode from its seed).
  ReferenceOptions o;
  o.policy = ReferencePolicy::kOracleRisk;
  const auto oracle = make_reference_policy(c, o);
  const auto all = run_reference_episodes(c, 2, 7, *oracle);
  for (int e : {0, 4}) {
    int observed = 0;
    const EpisodeStats alone = run_reference_episode(
        c, 7, e, *oracle, [&](const CoverageWorld&, int episode) { observed += episode == e; });
    EXPECT_EQ(alone.map_index, all[e].map_index);
    EXPECT_EQ(alone.seed, all[e].seed);
    EXPECT_EQ(alone.length, all[e].length);
    EXPECT_EQ(alone.covered_safe_cells, all[e].covered_safe_cells);
    EXPECT_EQ(alone.j_risk, all[e].j_risk);
    EXPECT_EQ(alone.episode, e);
    EXPECT_EQ(observed, alone.length + 1);  // after the reset and after every step
  }
  EXPECT_THROW(run_reference_episode(c, 7, -1, *oracle), std::invalid_argument);
}

TEST(ReferencePolicies, ParsesTheirNames) {
  for (auto kind : {ReferencePolicy::kOracleSafe, ReferencePolicy::kOracleRisk,
                    ReferencePolicy::kLocalGreedy}) {
    EXPECT_EQ(parse_reference_policy(to_string(kind)), kind);
  }
  EXPECT_THROW(parse_reference_policy("greedy"), std::invalid_argument);
}

}  // namespace
}  // namespace fmea::env
