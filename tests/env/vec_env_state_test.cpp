// VecEnv::save_state / load_state: a resumed run equals the uninterrupted one, and a state that
// does not fit is rejected with a message and changes nothing.
#include "fmea/env/vec_env.hpp"

#include "env_test_util.hpp"
#include "fmea/env/scripted.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstring>
#include <string>
#include <vector>

#include "alloc_counter.hpp"

namespace fmea::env {
namespace {

using ::testing::HasSubstr;

template <typename T>
void hash_value(testing::Hasher& h, const T& x) {
  h.bytes(&x, sizeof x);
}

void hash_stats(testing::Hasher& h, const EpisodeStats& s) {
  hash_value(h, s.episode);
  hash_value(h, s.env);
  hash_value(h, s.map_index);
  hash_value(h, s.map_seed);
  hash_value(h, s.seed);
  hash_value(h, s.length);
  hash_value(h, s.terminated);
  hash_value(h, s.truncated);
  hash_value(h, s.safe_coverage);
  hash_value(h, s.covered_safe_cells);
  hash_value(h, s.safe_cells);
  hash_value(h, s.violations);
  hash_value(h, s.j_risk);
  hash_value(h, s.realized_severity);
  hash_value(h, s.failures);
  h.span(s.effect_counts);
  hash_value(h, s.aborted_agents);
  hash_value(h, s.episode_return);
}

// Every output buffer, the events, failures and finished episodes of the last step, the
// counters and what each world shows (positions, running statistics, infos).
std::uint64_t outputs_hash(const VecEnv& v) {
  testing::Hasher h;
  for (auto s : {v.observations(), v.features(), v.rewards(), v.costs(), v.violations(), v.alive(),
                 v.state_grid(), v.state_features(), v.done(), v.terminated(), v.truncated(),
                 v.final_observations(), v.final_features(), v.final_state_grid(),
                 v.final_state_features()}) {
    h.span(s);
  }
  h.span(v.next_cell_classes());
  for (const semantics::Event& e : v.events()) {
    hash_value(h, e.episode);
    hash_value(h, e.t);
    hash_value(h, e.agent);
    hash_value(h, e.cause);
    hash_value(h, e.mode);
    hash_value(h, e.effect);
    hash_value(h, e.confidence);
  }
  for (const Failure& f : v.failures()) {
    hash_value(h, f.env);
    hash_value(h, f.agent);
    hash_value(h, f.cause);
    hash_value(h, f.true_mode);
    hash_value(h, f.true_effect);
    hash_value(h, f.kind);
  }
  for (const EpisodeStats& s : v.finished_episodes()) hash_stats(h, s);
  hash_value(h, v.total_env_steps());
  hash_value(h, v.episode_seed(v.total_env_steps()));
  for (int e = 0; e < v.num_envs(); ++e) {
    const CoverageWorld& w = v.world(e);
    h.span(w.positions());
    hash_value(h, w.t());
    hash_value(h, w.map_index());
    hash_stats(h, w.stats());
    for (const AgentInfo& info : w.last().infos) {
      hash_value(h, info.action);
      hash_value(h, info.alive);
      hash_value(h, info.credited);
      hash_value(h, info.failure);
      hash_value(h, info.true_effect);
      hash_value(h, info.frozen_steps);
      hash_value(h, info.coverage_loss_steps);
      hash_value(h, info.damaged);
    }
    hash_value(h, w.last().events.size());
  }
  return h.h;
}

struct Case {
  const char* name;
  EnvConfig config;
  int num_envs;
  VecEnvOptions options;
};

// Noise of both kinds and every effect at work, over several shapes and option sets.
std::vector<Case> cases() {
  std::vector<Case> out;
  EnvConfig busy;
  busy.density = kHighDensity;
  busy.t_max = 40;
  busy.observation_noise = 0.1;
  busy.actuation_noise = 0.1;
  out.push_back({"20x20, 5 agents, paper tables", busy, 6, {}});

  EnvConfig effects;
  effects.truth = testing::one_effect_tables();  // delay, coverage loss, damage, abort
  effects.width = 14;
  effects.height = 12;
  effects.num_agents = 3;
  effects.r_obs = 5;  // a view size without a specialized kernel
  effects.r_com = 4;
  effects.t_max = 25;
  effects.event_probability = 1.0;
  effects.effects.damage_failure_probability = 0.5;
  effects.observation_noise = 0.3;
  effects.actuation_noise = 0.2;
  effects.frontier_features = true;  // the team's memory is state too
  out.push_back({"14x12, 3 agents, one effect per cause, no final_*", effects, 5,
                 VecEnvOptions{true, true, false}});

  EnvConfig bare;
  bare.t_max = 30;
  bare.normalize_reward = true;
  bare.actuation_noise = 0.3;
  out.push_back({"dynamics only", bare, 3, VecEnvOptions{false, false, false}});
  return out;
}

struct Rollout {
  std::vector<std::vector<int>> actions;
  std::vector<std::uint64_t> hashes;
  long finished = 0, events = 0;
};

Rollout roll(VecEnv& v, RandomPolicy& policy, int steps) {
  Rollout r;
  std::vector<int> actions(static_cast<std::size_t>(v.num_envs()) * v.num_agents());
  for (int t = 0; t < steps; ++t) {
    policy.act(actions);
    v.step(actions);
    r.actions.push_back(actions);
    r.hashes.push_back(outputs_hash(v));
    r.finished += static_cast<long>(v.finished_episodes().size());
    r.events += static_cast<long>(v.events().size());
  }
  return r;
}

TEST(VecEnvState, ResumeContinuesBitForBit) {
  for (const Case& c : cases()) {
    SCOPED_TRACE(c.name);
    VecEnv a(c.config, c.num_envs, 21, c.options);
    RandomPolicy policy(5);
    const Rollout before = roll(a, policy, 3 * c.config.t_max + 7);
    ASSERT_GT(before.finished, 0);  // auto-resets happened before the save
    const std::string state = a.save_state();
    const std::uint64_t saved_hash = outputs_hash(a);
    const Rollout after = roll(a, policy, 2 * c.config.t_max + 11);
    EXPECT_GE(after.finished, c.num_envs);
    EXPECT_GT(after.events, 0);

    VecEnv b(c.config, c.num_envs, 1234, c.options);
    EXPECT_NE(outputs_hash(b), saved_hash);
    b.load_state(state);
    EXPECT_EQ(outputs_hash(b), saved_hash);
    EXPECT_TRUE(b.save_state() == state);
    for (std::size_t k = 0; k < after.actions.size(); ++k) {
      b.step(after.actions[k]);
      ASSERT_EQ(outputs_hash(b), after.hashes[k]) << "step " << k << " after the resume";
    }
    EXPECT_EQ(b.total_env_steps(), a.total_env_steps());
    ASSERT_EQ(b.finished_episodes().size(), a.finished_episodes().size());
    for (std::size_t k = 0; k < a.finished_episodes().size(); ++k) {
      EXPECT_EQ(b.finished_episodes()[k].episode, a.finished_episodes()[k].episode);
      EXPECT_EQ(b.finished_episodes()[k].j_risk, a.finished_episodes()[k].j_risk);
      EXPECT_EQ(b.finished_episodes()[k].effect_counts, a.finished_episodes()[k].effect_counts);
    }
    ASSERT_EQ(b.events().size(), a.events().size());
    for (std::size_t k = 0; k < a.events().size(); ++k) EXPECT_EQ(b.events()[k], a.events()[k]);
    EXPECT_EQ(b.episode_seed(12345), a.episode_seed(12345));
    EXPECT_TRUE(b.save_state() == a.save_state());
  }
}

TEST(VecEnvState, LoadingAnEarlierStateRewinds) {
  for (const Case& c : cases()) {
    SCOPED_TRACE(c.name);
    VecEnv v(c.config, c.num_envs, 8, c.options);
    RandomPolicy policy(2);
    roll(v, policy, c.config.t_max + 3);
    const std::string state = v.save_state();
    const Rollout first = roll(v, policy, 2 * c.config.t_max);
    v.load_state(state);
    for (std::size_t k = 0; k < first.actions.size(); ++k) {
      v.step(first.actions[k]);
      ASSERT_EQ(outputs_hash(v), first.hashes[k]) << "step " << k << " after the rewind";
    }
  }
}

TEST(VecEnvState, LoadKeepsTheBuffersAndStepStillAllocatesNothing) {
  const Case c = cases()[0];
  VecEnv a(c.config, c.num_envs, 3, c.options), b(c.config, c.num_envs, 4, c.options);
  RandomPolicy policy(9);
  roll(a, policy, 57);
  const float* observations = b.observations().data();
  const float* final_grid = b.final_state_grid().data();
  b.load_state(a.save_state());
  EXPECT_EQ(b.observations().data(), observations);
  EXPECT_EQ(b.final_state_grid().data(), final_grid);
  std::vector<int> actions(static_cast<std::size_t>(c.num_envs) * c.config.num_agents);
  long finished = 0;
  const long before = testing::allocation_count();
  for (int t = 0; t < 200; ++t) {
    policy.act(actions);
    b.step(actions);
    finished += static_cast<long>(b.finished_episodes().size());
  }
  EXPECT_EQ(testing::allocation_count() - before, 0);
  EXPECT_GT(finished, 10);
}

std::uint64_t fnv1a(const char* p, std::size_t n) {
  std::uint64_t h = 14695981039346656037ULL;
  for (std::size_t i = 0; i < n; ++i) {
    h ^= static_cast<unsigned char>(p[i]);
    h *= 1099511628211ULL;
  }
  return h;
}

// `state` with `extra` appended to its payload and a header that agrees (vec_env.hpp, Format).
std::string with_longer_payload(std::string state, const std::string& extra) {
  constexpr std::size_t kHeader = 28;
  state += extra;
  const std::uint64_t size = state.size() - kHeader;
  const std::uint64_t checksum = fnv1a(state.data() + kHeader, size);
  std::memcpy(state.data() + 12, &size, sizeof size);
  std::memcpy(state.data() + 20, &checksum, sizeof checksum);
  return state;
}

void expect_rejected(VecEnv& v, const std::string& state, const std::string& message) {
  SCOPED_TRACE(message);
  const std::string before = v.save_state();
  try {
    v.load_state(state);
    ADD_FAILURE() << "the state was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), HasSubstr(message));
  }
  EXPECT_TRUE(v.save_state() == before) << "a rejected state changed the VecEnv";
}

EnvConfig reject_config() {
  EnvConfig c;
  c.t_max = 40;
  c.observation_noise = 0.1;
  return c;
}

std::string stepped_state(const EnvConfig& c, int num_envs, VecEnvOptions options = {}) {
  VecEnv v(c, num_envs, 77, options);
  RandomPolicy policy(1);
  roll(v, policy, 45);
  return v.save_state();
}

TEST(VecEnvState, RejectsStatesOfAnotherVecEnvAndStaysUnchanged) {
  const EnvConfig c = reject_config();
  VecEnv v(c, 8, 2), twin(c, 8, 2);
  RandomPolicy policy(4), twin_policy(4);
  roll(v, policy, 50);
  roll(twin, twin_policy, 50);

  expect_rejected(v, stepped_state(c, 16), "state is for 16 envs, this VecEnv has 8");
  expect_rejected(v, stepped_state(c, 8, VecEnvOptions{true, true, false}),
                  "state was saved with options.final_observations = false, this VecEnv has true");
  EnvConfig t_max = c;
  t_max.t_max = 50;
  expect_rejected(v, stepped_state(t_max, 8),
                  "configuration differs: t_max is 50 in the state, 40 here");
  EnvConfig noise = c;
  noise.actuation_noise = 0.25;
  expect_rejected(v, stepped_state(noise, 8),
                  "configuration differs: actuation_noise is 0.25 in the state, 0.0 here");
  EnvConfig truth = c;
  truth.truth = testing::one_effect_tables();
  expect_rejected(v, stepped_state(truth, 8), "configuration differs: truth is {");
  EnvConfig maps = c;
  maps.map_seed_base = 5;
  expect_rejected(v, stepped_state(maps, 8), "configuration differs: map_seed_base is 5");

  const Rollout after = roll(v, policy, 60);
  const Rollout twin_after = roll(twin, twin_policy, 60);
  EXPECT_EQ(after.hashes, twin_after.hashes);
}

TEST(VecEnvState, RejectsOtherTruthTablesAndMapsByWhatDiffers) {
  EnvConfig one = reject_config();
  one.truth = testing::one_effect_tables();
  EnvConfig heavier = one;
  heavier.truth.severity[3] = 0.9;
  VecEnv v(one, 2, 0);
  expect_rejected(v, stepped_state(heavier, 2), "configuration differs: truth.");
  expect_rejected(v, stepped_state(heavier, 2), "is 0.9 in the state, 1.0 here");

  const semantics::Tables tables = testing::one_effect_tables();
  EnvConfig hand = testing::hand_config({"....", ".1..", "...."}, {{0, 0}, {3, 2}}, tables);
  hand.t_max = 10;
  EnvConfig other = testing::hand_config({"....", "..2.", "...."}, {{0, 0}, {3, 2}}, tables);
  other.t_max = 10;
  VecEnv h(hand, 3, 0);
  expect_rejected(h, stepped_state(other, 3), "configuration differs: map 0 is another map");
}

TEST(VecEnvState, RejectsBytesThatAreNotAWholeState) {
  const EnvConfig c = reject_config();
  VecEnv v(c, 4, 6);
  RandomPolicy policy(3);
  roll(v, policy, 33);
  const std::string state = stepped_state(c, 4);

  expect_rejected(v, "this is not a state at all", "not a VecEnv state (bad magic)");
  expect_rejected(v, std::string(5000, '\0'), "not a VecEnv state (bad magic)");
  expect_rejected(v, "", "truncated state (0 bytes");
  for (std::size_t size :
       {std::size_t{5}, std::size_t{20}, std::size_t{28}, state.size() / 2, state.size() - 1}) {
    expect_rejected(v, state.substr(0, size),
                    "truncated state (" + std::to_string(size) + " bytes");
  }
  std::string flipped = state;
  flipped[flipped.size() / 3] ^= 0x10;
  expect_rejected(v, flipped, "corrupt state: checksum mismatch");
  std::string version = state;
  version[8] = 2;
  expect_rejected(v, version, "state format version 2, this build reads version 1");
  expect_rejected(v, state + "xyz", "state followed by 3 bytes that are not part of it");
  // Found only once the whole content has been read: nothing was applied before.
  expect_rejected(v, with_longer_payload(state, "xyz"),
                  "corrupt state: 3 bytes after the last env");

  v.load_state(state);  // the VecEnv still takes a good one
  EXPECT_TRUE(v.save_state() == state);
}

}  // namespace
}  // namespace fmea::env
