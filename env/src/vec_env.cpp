#include "fmea/env/vec_env.hpp"

#include "random.hpp"
#include "world_core.hpp"

#include <algorithm>
#include <stdexcept>
#include <string>

namespace fmea::env {

using internal::Shared;
using internal::WorldCore;

struct VecEnv::Impl {
  std::shared_ptr<const Shared> shared;
  VecEnvOptions options;
  int b = 0, n = 0;
  std::uint64_t seed = 0;
  std::int64_t next_episode = 0;
  std::int64_t env_steps = 0;

  std::vector<float> observations, features, rewards, costs, violations, alive, state_grid,
      state_features, done, terminated, truncated;
  std::vector<std::int64_t> next;
  std::vector<float> final_observations, final_features, final_state_grid, final_state_features;

  std::vector<CoverageWorld> worlds;
  std::vector<semantics::Event> events;
  std::vector<Failure> failures;
  std::vector<EpisodeStats> finished;
  int num_finished = 0;

  WorldCore& core(int e) { return *worlds[static_cast<std::size_t>(e)].core_; }

  std::uint64_t episode_seed(std::int64_t episode) const {
    return internal::splitmix64(seed ^ internal::splitmix64(static_cast<std::uint64_t>(episode)));
  }

  void start_episode(int e) {
    const std::int64_t id = next_episode++;
    core(e).reset(episode_seed(id), static_cast<int>(id % shared->maps->size()), id);
  }
};

VecEnv::VecEnv(EnvConfig config, int num_envs, std::uint64_t seed, VecEnvOptions options)
    : impl_(std::make_unique<Impl>()) {
  if (num_envs < 1) {
    throw std::invalid_argument("VecEnv: num_envs = " + std::to_string(num_envs) +
                                ", expected >= 1");
  }
  Impl& m = *impl_;
  m.shared = std::make_shared<const Shared>(std::move(config));
  m.options = options;
  m.b = num_envs;
  m.n = m.shared->config.num_agents;
  m.seed = seed;
  const ObservationLayout& l = m.shared->layout;
  const auto rows = static_cast<std::size_t>(m.b) * m.n;
  const auto envs = static_cast<std::size_t>(m.b);
  const auto os = static_cast<std::size_t>(l.observation_size());
  const auto gs = static_cast<std::size_t>(l.state_grid_size());
  const auto fs = static_cast<std::size_t>(l.state_features);
  if (options.observations) {
    m.observations.assign(rows * os, 0.0f);
    m.features.assign(rows * l.features, 0.0f);
    m.next.assign(rows * kNumActions, 0);
    if (options.final_observations) {
      m.final_observations.assign(rows * os, 0.0f);
      m.final_features.assign(rows * l.features, 0.0f);
    }
  }
  if (options.state) {
    m.state_grid.assign(envs * gs, 0.0f);
    m.state_features.assign(envs * fs, 0.0f);
    if (options.final_observations) {
      m.final_state_grid.assign(envs * gs, 0.0f);
      m.final_state_features.assign(envs * fs, 0.0f);
    }
  }
  m.rewards.assign(rows, 0.0f);
  m.costs.assign(rows, 0.0f);
  m.violations.assign(rows, 0.0f);
  m.alive.assign(rows, 0.0f);
  m.done.assign(envs, 0.0f);
  m.terminated.assign(envs, 0.0f);
  m.truncated.assign(envs, 0.0f);
  m.events.reserve(rows);
  m.failures.reserve(rows);
  m.finished.assign(envs, EpisodeStats{});
  for (auto& s : m.finished) {
    s.effect_counts.assign(static_cast<std::size_t>(m.shared->config.truth.num_effects()), 0);
  }

  m.worlds.reserve(envs);
  for (int e = 0; e < m.b; ++e) {
    const std::size_t r0 = static_cast<std::size_t>(e) * m.n;
    internal::Outputs out;
    if (options.observations) {
      out.observations = m.observations.data() + r0 * os;
      out.features = m.features.data() + r0 * l.features;
      out.next_cell_classes = m.next.data() + r0 * kNumActions;
    }
    out.rewards = m.rewards.data() + r0;
    out.costs = m.costs.data() + r0;
    out.violations = m.violations.data() + r0;
    out.alive = m.alive.data() + r0;
    if (options.state) {
      out.state_grid = m.state_grid.data() + static_cast<std::size_t>(e) * gs;
      out.state_features = m.state_features.data() + static_cast<std::size_t>(e) * fs;
    }
    m.worlds.push_back(CoverageWorld(std::make_unique<WorldCore>(m.shared, e, &out)));
  }
  reset();
}

VecEnv::VecEnv(VecEnv&&) noexcept = default;
VecEnv& VecEnv::operator=(VecEnv&&) noexcept = default;
VecEnv::~VecEnv() = default;

void VecEnv::reset() {
  Impl& m = *impl_;
  for (int e = 0; e < m.b; ++e) m.start_episode(e);
  std::fill(m.rewards.begin(), m.rewards.end(), 0.0f);
  std::fill(m.costs.begin(), m.costs.end(), 0.0f);
  std::fill(m.violations.begin(), m.violations.end(), 0.0f);
  std::fill(m.done.begin(), m.done.end(), 0.0f);
  std::fill(m.terminated.begin(), m.terminated.end(), 0.0f);
  std::fill(m.truncated.begin(), m.truncated.end(), 0.0f);
  m.events.clear();
  m.failures.clear();
  m.num_finished = 0;
}

void VecEnv::reset(std::uint64_t seed) {
  impl_->seed = seed;
  impl_->next_episode = 0;
  impl_->env_steps = 0;
  reset();
}

void VecEnv::step(std::span<const int> actions) {
  Impl& m = *impl_;
  const std::size_t rows = static_cast<std::size_t>(m.b) * m.n;
  if (actions.size() != rows) {
    throw std::invalid_argument("VecEnv::step: " + std::to_string(actions.size()) +
                                " actions, expected num_envs x num_agents = " +
                                std::to_string(rows));
  }
  for (std::size_t i = 0; i < rows; ++i) {
    if (actions[i] < 0 || actions[i] >= kNumActions) {
      throw std::invalid_argument("VecEnv::step: action of env " + std::to_string(i / m.n) +
                                  ", agent " + std::to_string(i % m.n) + " = " +
                                  std::to_string(actions[i]) +
                                  ", expected 0..4 (up, down, left, right, stay)");
    }
  }
  const ObservationLayout& l = m.shared->layout;
  const auto os = static_cast<std::size_t>(l.observation_size());
  const auto gs = static_cast<std::size_t>(l.state_grid_size());
  const auto fs = static_cast<std::size_t>(l.state_features);
  m.events.clear();
  m.failures.clear();
  m.num_finished = 0;
  for (int e = 0; e < m.b; ++e) {
    WorldCore& c = m.core(e);
    c.step(actions.data() + static_cast<std::size_t>(e) * m.n);
    m.events.insert(m.events.end(), c.events.begin(), c.events.end());
    m.failures.insert(m.failures.end(), c.failures.begin(), c.failures.end());
    const bool done = c.done();
    m.done[e] = done ? 1.0f : 0.0f;
    m.terminated[e] = c.terminated ? 1.0f : 0.0f;
    m.truncated[e] = c.truncated ? 1.0f : 0.0f;
    if (!done) continue;
    m.finished[static_cast<std::size_t>(m.num_finished++)] = c.stats;
    if (m.options.final_observations) {
      const std::size_t r0 = static_cast<std::size_t>(e) * m.n;
      if (m.options.observations) {
        std::copy_n(m.observations.begin() + r0 * os, m.n * os,
                    m.final_observations.begin() + r0 * os);
        std::copy_n(m.features.begin() + r0 * l.features, m.n * l.features,
                    m.final_features.begin() + r0 * l.features);
      }
      if (m.options.state) {
        std::copy_n(m.state_grid.begin() + e * gs, gs, m.final_state_grid.begin() + e * gs);
        std::copy_n(m.state_features.begin() + e * fs, fs,
                    m.final_state_features.begin() + e * fs);
      }
    }
    m.start_episode(e);
  }
  m.env_steps += m.b;
}

int VecEnv::num_envs() const { return impl_->b; }
int VecEnv::num_agents() const { return impl_->n; }
const ObservationLayout& VecEnv::layout() const { return impl_->shared->layout; }
const EnvConfig& VecEnv::config() const { return impl_->shared->config; }
const MapSet& VecEnv::maps() const { return *impl_->shared->maps; }
std::span<const float> VecEnv::observations() const { return impl_->observations; }
std::span<const float> VecEnv::features() const { return impl_->features; }
std::span<const std::int64_t> VecEnv::next_cell_classes() const { return impl_->next; }
std::span<const float> VecEnv::rewards() const { return impl_->rewards; }
std::span<const float> VecEnv::costs() const { return impl_->costs; }
std::span<const float> VecEnv::violations() const { return impl_->violations; }
std::span<const float> VecEnv::alive() const { return impl_->alive; }
std::span<const float> VecEnv::state_grid() const { return impl_->state_grid; }
std::span<const float> VecEnv::state_features() const { return impl_->state_features; }
std::span<const float> VecEnv::done() const { return impl_->done; }
std::span<const float> VecEnv::terminated() const { return impl_->terminated; }
std::span<const float> VecEnv::truncated() const { return impl_->truncated; }
std::span<const float> VecEnv::final_observations() const { return impl_->final_observations; }
std::span<const float> VecEnv::final_features() const { return impl_->final_features; }
std::span<const float> VecEnv::final_state_grid() const { return impl_->final_state_grid; }
std::span<const float> VecEnv::final_state_features() const {
  return impl_->final_state_features;
}
std::span<const semantics::Event> VecEnv::events() const { return impl_->events; }
std::span<const Failure> VecEnv::failures() const { return impl_->failures; }
std::span<const EpisodeStats> VecEnv::finished_episodes() const {
  return {impl_->finished.data(), static_cast<std::size_t>(impl_->num_finished)};
}
std::int64_t VecEnv::total_env_steps() const { return impl_->env_steps; }
std::uint64_t VecEnv::episode_seed(std::int64_t episode) const {
  return impl_->episode_seed(episode);
}
const CoverageWorld& VecEnv::world(int env) const {
  if (env < 0 || env >= impl_->b) {
    throw std::out_of_range("VecEnv::world: env = " + std::to_string(env) + ", expected 0.." +
                            std::to_string(impl_->b - 1));
  }
  return impl_->worlds[static_cast<std::size_t>(env)];
}

}  // namespace fmea::env
