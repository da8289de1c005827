#include "fmea/env/vec_env.hpp"

#include "env_test_util.hpp"
#include "fmea/env/scripted.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "alloc_counter.hpp"

#include <set>

namespace fmea::env {
namespace {

using ::testing::HasSubstr;

EnvConfig busy_config() {
  EnvConfig c;
  c.density = kHighDensity;
  c.t_max = 40;
  c.observation_noise = 0.1;
  c.actuation_noise = 0.1;
  return c;
}

template <typename T>
std::vector<T> rows(std::span<const T> s, std::size_t first, std::size_t count) {
  return std::vector<T>(s.begin() + first, s.begin() + first + count);
}

TEST(VecEnv, BuffersHaveTheDocumentedShapes) {
  VecEnv v(EnvConfig{}, 3, 0);
  const ObservationLayout& l = v.layout();
  EXPECT_EQ(l.channels, 9);
  EXPECT_EQ(l.view, 9);
  EXPECT_EQ(l.features, 15);
  EXPECT_EQ(v.observations().size(), 3u * 5 * 9 * 9 * 9);
  EXPECT_EQ(v.features().size(), 3u * 5 * 15);
  EXPECT_EQ(v.next_cell_classes().size(), 3u * 5 * 5);
  for (auto s : {v.rewards(), v.costs(), v.violations(), v.alive()}) EXPECT_EQ(s.size(), 15u);
  EXPECT_EQ(v.state_grid().size(), 3u * 8 * 20 * 20);
  EXPECT_EQ(v.state_features().size(), 3u * 32);
  for (auto s : {v.done(), v.terminated(), v.truncated()}) EXPECT_EQ(s.size(), 3u);
  EXPECT_EQ(v.final_observations().size(), v.observations().size());
  EXPECT_EQ(v.final_state_grid().size(), v.state_grid().size());
  for (float a : v.alive()) EXPECT_EQ(a, 1.0f);
}

// Each env of a VecEnv is exactly a CoverageWorld replaying its episodes.
TEST(VecEnv, EveryEnvIsAWorldReplayingItsEpisodes) {
  const EnvConfig c = busy_config();
  const int b = 3, n = c.num_agents;
  VecEnv v(c, b, 99);
  const ObservationLayout& l = v.layout();
  const std::size_t os = l.observation_size(), gs = l.state_grid_size();
  std::vector<CoverageWorld> worlds;
  for (int e = 0; e < b; ++e) {
    worlds.emplace_back(c);
    worlds.back().reset(v.episode_seed(e), e % v.maps().size());
  }
  RandomPolicy policy(7);
  std::vector<int> actions(static_cast<std::size_t>(b) * n);
  int finished = 0;
  for (int t = 0; t < 150; ++t) {
    policy.act(actions);
    v.step(actions);
    int finished_seen = 0;
    for (int e = 0; e < b; ++e) {
      CoverageWorld& w = worlds[e];
      const WorldStep& s = w.step(std::span<const int>(actions).subspan(e * n, n));
      const std::size_t r0 = static_cast<std::size_t>(e) * n;
      ASSERT_EQ(rows(v.rewards(), r0, n), std::vector<float>(s.rewards.begin(), s.rewards.end()));
      ASSERT_EQ(rows(v.costs(), r0, n), std::vector<float>(s.costs.begin(), s.costs.end()));
      ASSERT_EQ(rows(v.violations(), r0, n),
                std::vector<float>(s.violations.begin(), s.violations.end()));
      ASSERT_EQ(v.done()[e], w.done() ? 1.0f : 0.0f);
      ASSERT_EQ(v.truncated()[e], s.truncated ? 1.0f : 0.0f);
      std::vector<int> vec_modes, world_modes;
      for (std::size_t k = 0; k < v.events().size(); ++k) {
        if (v.failures()[k].env == e) vec_modes.push_back(v.events()[k].mode);
      }
      for (const auto& ev : s.events) world_modes.push_back(ev.mode);
      ASSERT_EQ(vec_modes, world_modes);
      if (w.done()) {
        ++finished;
        const EpisodeStats& fs = v.finished_episodes()[finished_seen++];
        EXPECT_EQ(fs.env, e);
        EXPECT_EQ(fs.length, w.stats().length);
        EXPECT_EQ(fs.violations, w.stats().violations);
        EXPECT_DOUBLE_EQ(fs.j_risk, w.stats().j_risk);
        EXPECT_DOUBLE_EQ(fs.safe_coverage, w.stats().safe_coverage);
        EXPECT_EQ(fs.effect_counts, w.stats().effect_counts);
        ASSERT_EQ(rows(v.final_observations(), r0 * os, n * os),
                  std::vector<float>(s.observations.begin(), s.observations.end()));
        ASSERT_EQ(rows(v.final_state_grid(), e * gs, gs),
                  std::vector<float>(w.state().grid.begin(), w.state().grid.end()));
        const std::int64_t id = v.world(e).stats().episode;
        w.reset(v.episode_seed(id), static_cast<int>(id % v.maps().size()));
      }
      ASSERT_EQ(rows(v.observations(), r0 * os, n * os),
                std::vector<float>(w.last().observations.begin(), w.last().observations.end()));
      ASSERT_EQ(rows(v.features(), r0 * l.features, n * l.features),
                std::vector<float>(w.last().features.begin(), w.last().features.end()));
      ASSERT_EQ(rows(v.next_cell_classes(), r0 * 5, n * 5),
                std::vector<std::int64_t>(w.last().next_cell_classes.begin(),
                                          w.last().next_cell_classes.end()));
      ASSERT_EQ(rows(v.alive(), r0, n),
                std::vector<float>(w.last().alive.begin(), w.last().alive.end()));
      ASSERT_EQ(rows(v.state_grid(), e * gs, gs),
                std::vector<float>(w.state().grid.begin(), w.state().grid.end()));
    }
    ASSERT_EQ(static_cast<int>(v.finished_episodes().size()), finished_seen);
  }
  EXPECT_GE(finished, 9);  // t_max = 40: at least 3 episodes per env
}

TEST(VecEnv, AutoResetNumbersEpisodesAndCyclesMaps) {
  EnvConfig c;
  c.t_max = 3;
  c.event_probability = 0.0;
  VecEnv v(c, 4, 1);
  std::vector<int> stay(20, 4);
  for (int round = 0; round < 6; ++round) {
    for (int t = 1; t <= 3; ++t) {
      v.step(stay);
      for (int e = 0; e < 4; ++e) EXPECT_EQ(v.done()[e], t == 3 ? 1.0f : 0.0f);
    }
    ASSERT_EQ(v.finished_episodes().size(), 4u);
    for (int e = 0; e < 4; ++e) {
      const EpisodeStats& s = v.finished_episodes()[e];
      EXPECT_EQ(s.episode, 4 * round + e);
      EXPECT_EQ(s.env, e);
      EXPECT_EQ(s.map_index, (4 * round + e) % 20);
      EXPECT_EQ(s.length, 3);
      EXPECT_TRUE(s.truncated);
      EXPECT_FALSE(s.terminated);
      EXPECT_EQ(v.world(e).stats().episode, 4 * (round + 1) + e);
      EXPECT_EQ(v.world(e).map_index(), (4 * (round + 1) + e) % 20);
      EXPECT_EQ(v.world(e).t(), 0);
      EXPECT_EQ(v.features()[static_cast<std::size_t>(e) * 5 * 15 + 2], 0.0f);  // t / t_max
      EXPECT_FLOAT_EQ(v.final_features()[static_cast<std::size_t>(e) * 5 * 15 + 2], 1.0f);
    }
  }
  EXPECT_EQ(v.total_env_steps(), 4 * 18);
}

TEST(VecEnv, EventsNameTheirGlobalEpisodeAndStep) {
  EnvConfig c = busy_config();
  c.event_probability = 1.0;
  c.t_max = 25;
  VecEnv v(c, 4, 5);
  RandomPolicy policy(3);
  std::vector<int> actions(20);
  std::size_t events = 0;
  for (int t = 0; t < 200; ++t) {
    policy.act(actions);
    v.step(actions);
    ASSERT_EQ(v.events().size(), v.failures().size());
    for (std::size_t k = 0; k < v.events().size(); ++k) {
      const auto& e = v.events()[k];
      const Failure& f = v.failures()[k];
      ASSERT_GE(f.env, 0);
      ASSERT_LT(f.env, 4);
      EXPECT_EQ(e.agent, f.agent);
      if (v.done()[f.env] == 0.0f) {
        EXPECT_EQ(e.episode, v.world(f.env).stats().episode);
        EXPECT_EQ(e.t, v.world(f.env).t());
      } else {
        const auto finished = v.finished_episodes();
        const auto it = std::find_if(finished.begin(), finished.end(),
                                     [&](const EpisodeStats& s) { return s.env == f.env; });
        ASSERT_NE(it, finished.end());
        EXPECT_EQ(e.episode, it->episode);
        EXPECT_EQ(e.t, it->length);
      }
      ++events;
    }
  }
  EXPECT_GT(events, 500u);
}

std::uint64_t vec_rollout_hash(VecEnv& v, std::uint64_t policy_seed, int steps) {
  testing::Hasher h;
  RandomPolicy policy(policy_seed);
  std::vector<int> actions(static_cast<std::size_t>(v.num_envs()) * v.num_agents());
  h.span(v.observations());
  for (int t = 0; t < steps; ++t) {
    policy.act(actions);
    v.step(actions);
    h.span(v.observations());
    h.span(v.features());
    h.span(v.rewards());
    h.span(v.costs());
    h.span(v.done());
    h.span(v.state_grid());
    for (const auto& e : v.events()) h.bytes(&e.confidence, sizeof e.confidence);
  }
  return h.h;
}

TEST(VecEnv, SameSeedSameRollout) {
  const EnvConfig c = busy_config();
  VecEnv a(c, 6, 11), b(c, 6, 11), other(c, 6, 12);
  const std::uint64_t ha = vec_rollout_hash(a, 1, 300);
  EXPECT_EQ(ha, vec_rollout_hash(b, 1, 300));
  EXPECT_NE(ha, vec_rollout_hash(other, 1, 300));
  a.reset(11);
  EXPECT_EQ(vec_rollout_hash(a, 1, 300), ha);
}

TEST(VecEnv, StepAllocatesNothingAutoResetsIncluded) {
  EnvConfig c = busy_config();
  c.t_max = 30;
  VecEnv v(c, 8, 3);
  RandomPolicy policy(9);
  std::vector<int> actions(40);
  for (int t = 0; t < 5; ++t) {
    policy.act(actions);
    v.step(actions);
  }
  long finished = 0, events = 0;
  const long before = testing::allocation_count();
  for (int t = 0; t < 600; ++t) {
    policy.act(actions);
    v.step(actions);
    finished += static_cast<long>(v.finished_episodes().size());
    events += static_cast<long>(v.events().size());
  }
  EXPECT_EQ(testing::allocation_count() - before, 0);
  EXPECT_GT(finished, 100);
  EXPECT_GT(events, 1000);
}

// Observation noise has its own generator, so leaving out the observations changes nothing else.
TEST(VecEnv, DynamicsOnlyGivesTheSameDynamics) {
  EnvConfig c;
  c.density = kHighDensity;
  c.t_max = 60;
  c.observation_noise = 0.2;
  c.actuation_noise = 0.1;
  VecEnv full(c, 4, 2), bare(c, 4, 2, VecEnvOptions{false, false, false});
  EXPECT_TRUE(bare.observations().empty());
  EXPECT_TRUE(bare.state_grid().empty());
  EXPECT_TRUE(bare.final_observations().empty());
  RandomPolicy policy(1);
  std::vector<int> actions(20);
  for (int t = 0; t < 200; ++t) {
    policy.act(actions);
    full.step(actions);
    bare.step(actions);
    ASSERT_TRUE(std::equal(full.rewards().begin(), full.rewards().end(), bare.rewards().begin()));
    ASSERT_TRUE(std::equal(full.costs().begin(), full.costs().end(), bare.costs().begin()));
    ASSERT_TRUE(std::equal(full.alive().begin(), full.alive().end(), bare.alive().begin()));
    ASSERT_TRUE(std::equal(full.done().begin(), full.done().end(), bare.done().begin()));
  }
}

TEST(VecEnv, RejectsBadInput) {
  EXPECT_THROW(VecEnv(EnvConfig{}, 0, 0), std::invalid_argument);
  VecEnv v(EnvConfig{}, 2, 0);
  std::vector<int> actions(10, 0);
  actions[7] = 5;
  try {
    v.step(actions);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), HasSubstr("action of env 1, agent 2 = 5"));
  }
  try {
    v.step(std::vector<int>(9, 0));
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), HasSubstr("9 actions, expected num_envs x num_agents = 10"));
  }
  EXPECT_THROW(v.world(2), std::out_of_range);
}

// Two shards of B envs start the episodes one VecEnv of 2B envs starts (same seeds, maps, first
// observations, and with the same actions the same steps), then take disjoint ids.
TEST(VecEnv, ShardsStartTheEpisodesOfOneLargerVecEnvThenDisjointOnes) {
  const EnvConfig c = busy_config();
  const int b = 2, n = c.num_agents;
  VecEnv whole(c, 2 * b, 11);
  std::vector<VecEnv> shards;
  for (int s = 0; s < 2; ++s) {
    shards.emplace_back(c, b, 11, VecEnvOptions{.shard = s, .num_shards = 2});
  }
  const std::size_t os = whole.layout().observation_size();
  RandomPolicy policy(3);
  std::vector<int> actions(static_cast<std::size_t>(2 * b * n));
  std::set<std::int64_t> ids[2];
  bool any_ended = false;  // until then every step of the shards is the whole one's
  int compared = 0;
  for (int t = 0; t < 3 * c.t_max; ++t) {
    if (!any_ended) {
      const std::size_t per_shard = static_cast<std::size_t>(b) * n * os;
      for (int s = 0; s < 2; ++s) {
        EXPECT_EQ(rows(whole.observations(), s * per_shard, per_shard),
                  rows(shards[s].observations(), 0, per_shard))
            << "shard " << s << ", step " << t;
      }
      ++compared;
    }
    policy.act(actions);
    whole.step(actions);
    any_ended = any_ended || !whole.finished_episodes().empty();
    for (int s = 0; s < 2; ++s) {
      const auto first = static_cast<std::size_t>(s * b * n);
      shards[s].step(std::span<const int>(actions).subspan(first, static_cast<std::size_t>(b * n)));
      for (const auto& ep : shards[s].finished_episodes()) {
        ids[s].insert(ep.episode);
        if (ep.episode < 2 * b) {
          EXPECT_EQ(ep.seed, whole.episode_seed(ep.episode));
        }
      }
    }
  }
  EXPECT_GT(compared, 5);
  EXPECT_EQ(ids[0].count(0), 1u);
  EXPECT_EQ(ids[1].count(b), 1u);
  ASSERT_GT(ids[0].size(), static_cast<std::size_t>(b));
  for (auto id : ids[0]) EXPECT_EQ(ids[1].count(id), 0u) << "episode " << id << " on both shards";
  EXPECT_THROW(VecEnv(c, b, 11, VecEnvOptions{.shard = 2, .num_shards = 2}),
               std::invalid_argument);
}

}  // namespace
}  // namespace fmea::env
