#include "fmea/env/vec_env.hpp"

#include "fmea/semantics/strict_json.hpp"

#include "random.hpp"
#include "state_io.hpp"
#include "world_core.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <string>
#include <string_view>

namespace fmea::env {

using internal::Shared;
using internal::StateReader;
using internal::StateWriter;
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

  // The global id of the c-th episode this VecEnv starts (shards: vec_env.hpp).
  std::int64_t episode_id(std::int64_t c) const {
    const std::int64_t shards = options.num_shards, s = options.shard;
    return c < b ? s * b + c : shards * b + (c - b) * shards + s;
  }

  void start_episode(int e) {
    const std::int64_t id = episode_id(next_episode++);
    core(e).reset(episode_seed(id), static_cast<int>(id % shared->maps->size()), id);
  }

  // Buffers and worlds for `num_envs` envs of `config_shared`, before the first reset().
  void build(std::shared_ptr<const Shared> config_shared, int num_envs, std::uint64_t reset_seed,
             VecEnvOptions env_options);

  // Every dynamic field in state order; Self is Impl (load) or const Impl (save).
  template <typename Ar, typename Self>
  static void transfer(Ar& ar, Self& m);
};

void VecEnv::Impl::build(std::shared_ptr<const Shared> config_shared, int num_envs,
                         std::uint64_t reset_seed, VecEnvOptions env_options) {
  shared = std::move(config_shared);
  options = env_options;
  b = num_envs;
  n = shared->config.num_agents;
  seed = reset_seed;
  const ObservationLayout& l = shared->layout;
  const auto rows = static_cast<std::size_t>(b) * n;
  const auto envs = static_cast<std::size_t>(b);
  const auto os = static_cast<std::size_t>(l.observation_size());
  const auto gs = static_cast<std::size_t>(l.state_grid_size());
  const auto fs = static_cast<std::size_t>(l.state_features);
  if (options.observations) {
    observations.assign(rows * os, 0.0f);
    features.assign(rows * l.features, 0.0f);
    next.assign(rows * kNumActions, 0);
    if (options.final_observations) {
      final_observations.assign(rows * os, 0.0f);
      final_features.assign(rows * l.features, 0.0f);
    }
  }
  if (options.state) {
    state_grid.assign(envs * gs, 0.0f);
    state_features.assign(envs * fs, 0.0f);
    if (options.final_observations) {
      final_state_grid.assign(envs * gs, 0.0f);
      final_state_features.assign(envs * fs, 0.0f);
    }
  }
  rewards.assign(rows, 0.0f);
  costs.assign(rows, 0.0f);
  violations.assign(rows, 0.0f);
  alive.assign(rows, 0.0f);
  done.assign(envs, 0.0f);
  terminated.assign(envs, 0.0f);
  truncated.assign(envs, 0.0f);
  events.reserve(rows);
  failures.reserve(rows);
  finished.assign(envs, EpisodeStats{});
  for (auto& s : finished) {
    s.effect_counts.assign(static_cast<std::size_t>(shared->config.truth.num_effects()), 0);
  }

  worlds.reserve(envs);
  for (int e = 0; e < b; ++e) {
    const std::size_t r0 = static_cast<std::size_t>(e) * n;
    internal::Outputs out;
    if (options.observations) {
      out.observations = observations.data() + r0 * os;
      out.features = features.data() + r0 * l.features;
      out.next_cell_classes = next.data() + r0 * kNumActions;
    }
    out.rewards = rewards.data() + r0;
    out.costs = costs.data() + r0;
    out.violations = violations.data() + r0;
    out.alive = alive.data() + r0;
    if (options.state) {
      out.state_grid = state_grid.data() + static_cast<std::size_t>(e) * gs;
      out.state_features = state_features.data() + static_cast<std::size_t>(e) * fs;
    }
    worlds.push_back(CoverageWorld(std::make_unique<WorldCore>(shared, e, &out)));
  }
}

template <typename Ar, typename Self>
void VecEnv::Impl::transfer(Ar& ar, Self& m) {
  using internal::bounded_sequence;
  using internal::fixed_sequence;
  ar.value(m.seed);
  ar.value(m.next_episode);
  ar.value(m.env_steps);
  ar.value(m.num_finished);
  fixed_sequence(ar, m.observations, "observations");
  fixed_sequence(ar, m.features, "features");
  fixed_sequence(ar, m.next, "next-cell classes");
  fixed_sequence(ar, m.rewards, "rewards");
  fixed_sequence(ar, m.costs, "costs");
  fixed_sequence(ar, m.violations, "violations");
  fixed_sequence(ar, m.alive, "alive");
  fixed_sequence(ar, m.state_grid, "state grid");
  fixed_sequence(ar, m.state_features, "state features");
  fixed_sequence(ar, m.done, "done");
  fixed_sequence(ar, m.terminated, "terminated");
  fixed_sequence(ar, m.truncated, "truncated");
  fixed_sequence(ar, m.final_observations, "final observations");
  fixed_sequence(ar, m.final_features, "final features");
  fixed_sequence(ar, m.final_state_grid, "final state grid");
  fixed_sequence(ar, m.final_state_features, "final state features");
  const auto rows = static_cast<std::size_t>(m.b) * m.n;
  bounded_sequence(ar, m.events, rows, "events");
  bounded_sequence(ar, m.failures, rows, "failures");
  fixed_sequence(ar, m.finished, "finished episodes");
  if constexpr (Ar::kLoading) {
    if (m.num_finished < 0 || m.num_finished > m.b) {
      internal::corrupt_state(std::to_string(m.num_finished) +
                              " finished episodes in one step of " + std::to_string(m.b) + " envs");
    }
  }
  for (const CoverageWorld& w : m.worlds) internal::transfer_world(ar, *w.core_);
}

namespace {

// The state file's header: magic, format version, payload size, FNV-1a 64 of the payload.
constexpr std::string_view kStateMagic = "FMEAVENV";
constexpr std::uint32_t kStateVersion = 1;
constexpr std::size_t kStateSizeAt = 12, kStateChecksumAt = 20, kStateHeaderSize = 28;

// What a state must match: shapes, options and the configuration.
struct StateIdentity {
  int num_envs = 0;
  VecEnvOptions options;
  std::uint64_t fingerprint = 0;  // of config_json and map_fingerprints
  std::string config_json;        // env_config_to_json without the maps
  std::vector<std::uint64_t> map_fingerprints;
};

StateIdentity identity_of(int num_envs, const VecEnvOptions& options, const Shared& shared) {
  StateIdentity id;
  id.num_envs = num_envs;
  id.options = options;
  EnvConfig config = shared.config;
  config.maps = nullptr;  // named by their fingerprints instead
  id.config_json = env_config_to_json(config);
  id.fingerprint = internal::fnv1a(id.config_json.data(), id.config_json.size());
  for (const Map& m : shared.maps->maps) {
    id.map_fingerprints.push_back(m.fingerprint());
    id.fingerprint =
        internal::fnv1a(&id.map_fingerprints.back(), sizeof(std::uint64_t), id.fingerprint);
  }
  return id;
}

template <typename Ar, internal::Is<StateIdentity> T>
void identity_fields(Ar& ar, T& id) {
  ar.value(id.num_envs);
  ar.value(id.options.observations);
  ar.value(id.options.state);
  ar.value(id.options.final_observations);
  ar.value(id.fingerprint);
  ar.text(id.config_json);
  // A map set holds at most one map per remaining 8 bytes.
  internal::bounded_sequence(ar, id.map_fingerprints, std::numeric_limits<std::size_t>::max(),
                             "map fingerprints");
}

[[noreturn]] void reject(const std::string& problem) {
  throw std::invalid_argument("VecEnv::load_state: " + problem);
}

std::string brief(const nlohmann::json& j) {
  std::string s = j.dump();
  return s.size() <= 60 ? s : s.substr(0, 57) + "...";
}

// The first place where two configurations differ, e.g. "t_max is 40 in the state, 50 here";
// empty when they are equal.
std::string first_difference(const nlohmann::json& saved, const nlohmann::json& here,
                             const std::string& path) {
  if (saved == here) return "";
  const auto at = [&](const std::string& key) { return path.empty() ? key : path + "." + key; };
  if (saved.is_object() && here.is_object()) {
    for (auto it = saved.begin(); it != saved.end(); ++it) {
      if (!here.contains(it.key())) return at(it.key()) + " is set in the state, not here";
      std::string d = first_difference(it.value(), here[it.key()], at(it.key()));
      if (!d.empty()) return d;
    }
    for (auto it = here.begin(); it != here.end(); ++it) {
      if (!saved.contains(it.key())) return at(it.key()) + " is set here, not in the state";
    }
  }
  if (saved.is_array() && here.is_array()) {
    if (saved.size() != here.size()) {
      return path + " has " + std::to_string(saved.size()) + " entries in the state, " +
             std::to_string(here.size()) + " here";
    }
    for (std::size_t i = 0; i < saved.size(); ++i) {
      std::string d = first_difference(saved[i], here[i], path + "[" + std::to_string(i) + "]");
      if (!d.empty()) return d;
    }
  }
  return (path.empty() ? std::string("the configuration") : path) + " is " + brief(saved) +
         " in the state, " + brief(here) + " here";
}

void check_same(const StateIdentity& saved, const StateIdentity& here) {
  if (saved.num_envs != here.num_envs) {
    reject("state is for " + std::to_string(saved.num_envs) + " envs, this VecEnv has " +
           std::to_string(here.num_envs));
  }
  const auto option = [](const char* name, bool s, bool h) {
    if (s != h) {
      reject(std::string("state was saved with options.") + name + " = " + (s ? "true" : "false") +
             ", this VecEnv has " + (h ? "true" : "false"));
    }
  };
  option("observations", saved.options.observations, here.options.observations);
  option("state", saved.options.state, here.options.state);
  option("final_observations", saved.options.final_observations, here.options.final_observations);
  if (saved.fingerprint == here.fingerprint && saved.config_json == here.config_json &&
      saved.map_fingerprints == here.map_fingerprints) {
    return;
  }
  if (saved.config_json != here.config_json) {
    std::string d;
    try {
      // Strict: the saved text comes from a file, and first_difference recurses over it.
      d = first_difference(semantics::parse_json_strict(saved.config_json, "saved config"),
                           semantics::parse_json_strict(here.config_json, "config"), "");
    } catch (const std::exception&) {
      d = "the state's configuration is not valid JSON";
    }
    reject("configuration differs: " + d);
  }
  const auto& s = saved.map_fingerprints;
  const auto& h = here.map_fingerprints;
  if (s.size() != h.size()) {
    reject("configuration differs: the state's map set has " + std::to_string(s.size()) +
           " maps, this VecEnv's " + std::to_string(h.size()));
  }
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (s[i] != h[i]) {
      reject("configuration differs: map " + std::to_string(i) + " is another map (fingerprint " +
             std::to_string(s[i]) + " in the state, " + std::to_string(h[i]) + " here)");
    }
  }
  internal::corrupt_state("configuration fingerprint " + std::to_string(saved.fingerprint) +
                          " does not match its configuration");
}

// The buffers build() allocates, in bytes and 64-bit arithmetic, refused beyond
// kMaxVecEnvBufferBytes before anything is allocated: a config whose every value passes its own
// check (a large map, a wide view, many agents) can still ask for more memory than a machine has.
void refuse_oversized_buffers(const ObservationLayout& l, int num_envs,
                              const VecEnvOptions& options) {
  const std::uint64_t envs = static_cast<std::uint64_t>(num_envs);
  const std::uint64_t rows = envs * static_cast<std::uint64_t>(l.num_agents);
  const std::uint64_t copies = options.final_observations ? 2 : 1;
  std::uint64_t floats = 0;
  if (options.observations) {
    floats += copies * rows *
              (static_cast<std::uint64_t>(l.observation_size()) + static_cast<std::uint64_t>(l.features));
  }
  if (options.state) {
    floats += copies * envs *
              (static_cast<std::uint64_t>(l.state_grid_size()) + static_cast<std::uint64_t>(l.state_features));
  }
  const std::uint64_t bytes = floats * sizeof(float);  // < 2^64: every factor is bounded above
  if (bytes > kMaxVecEnvBufferBytes) {
    throw std::invalid_argument(
        "VecEnv: " + std::to_string(num_envs) + " envs x " + std::to_string(l.num_agents) +
        " agents need " + std::to_string(bytes >> 20) + " MiB of observation and state buffers (" +
        std::to_string(l.channels) + " x " + std::to_string(l.view) + " x " +
        std::to_string(l.view) + " floats per view, " + std::to_string(l.state_channels) + " x " +
        std::to_string(l.width) + " x " + std::to_string(l.height) + " per state), more than the " +
        std::to_string(kMaxVecEnvBufferBytes >> 20) +
        " MiB limit: use fewer envs or agents, a smaller r_obs or a smaller map");
  }
}

}  // namespace

VecEnv::VecEnv(EnvConfig config, int num_envs, std::uint64_t seed, VecEnvOptions options)
    : impl_(std::make_unique<Impl>()) {
  if (num_envs < 1) {
    throw std::invalid_argument("VecEnv: num_envs = " + std::to_string(num_envs) +
                                ", expected >= 1");
  }
  if (options.num_shards < 1 || options.shard < 0 || options.shard >= options.num_shards) {
    throw std::invalid_argument("VecEnv: shard " + std::to_string(options.shard) + " of " +
                                std::to_string(options.num_shards) +
                                ", expected 0 <= shard < num_shards");
  }
  auto shared = std::make_shared<const Shared>(std::move(config));
  refuse_oversized_buffers(shared->layout, num_envs, options);
  impl_->build(std::move(shared), num_envs, seed, options);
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
  if (episode < 0) {
    throw std::out_of_range("VecEnv::episode_seed: episode = " + std::to_string(episode) +
                            ", expected a global episode id >= 0");
  }
  return impl_->episode_seed(episode);
}

std::string VecEnv::save_state() const {
  const Impl& m = *impl_;
  std::string out;
  out.append(kStateMagic);
  StateWriter w(out);
  w.value(kStateVersion);
  w.value(std::uint64_t{0});  // payload size and checksum, filled in below
  w.value(std::uint64_t{0});
  const StateIdentity id = identity_of(m.b, m.options, *m.shared);
  identity_fields(w, id);
  Impl::transfer(w, m);
  const std::uint64_t size = out.size() - kStateHeaderSize;
  const std::uint64_t checksum = internal::fnv1a(out.data() + kStateHeaderSize, size);
  std::memcpy(out.data() + kStateSizeAt, &size, sizeof size);
  std::memcpy(out.data() + kStateChecksumAt, &checksum, sizeof checksum);
  return out;
}

void VecEnv::load_state(const std::string& state) {
  Impl& m = *impl_;
  const std::string_view bytes(state);
  if (bytes.size() < kStateMagic.size() && kStateMagic.starts_with(bytes)) {
    reject("truncated state (" + std::to_string(bytes.size()) + " bytes, a state starts with a " +
           std::to_string(kStateHeaderSize) + "-byte header)");
  }
  if (!bytes.starts_with(kStateMagic)) reject("not a VecEnv state (bad magic)");
  if (bytes.size() < kStateHeaderSize) {
    reject("truncated state (" + std::to_string(bytes.size()) + " bytes, a state starts with a " +
           std::to_string(kStateHeaderSize) + "-byte header)");
  }
  StateReader header(bytes.substr(kStateMagic.size(), kStateHeaderSize - kStateMagic.size()));
  std::uint32_t version = 0;
  std::uint64_t size = 0, checksum = 0;
  header.value(version);
  header.value(size);
  header.value(checksum);
  if (version != kStateVersion) {
    reject("state format version " + std::to_string(version) + ", this build reads version " +
           std::to_string(kStateVersion));
  }
  const std::string_view payload = bytes.substr(kStateHeaderSize);
  if (payload.size() < size) {
    reject("truncated state (" + std::to_string(bytes.size()) + " bytes, expected " +
           std::to_string(kStateHeaderSize + size) + ")");
  }
  if (payload.size() > size) {
    reject("state followed by " + std::to_string(payload.size() - size) +
           " bytes that are not part of it");
  }
  if (internal::fnv1a(payload.data(), payload.size()) != checksum) {
    internal::corrupt_state("checksum mismatch");
  }
  StateReader r(payload);
  StateIdentity saved;
  identity_fields(r, saved);
  check_same(saved, identity_of(m.b, m.options, *m.shared));
  // First into a scratch VecEnv of the same shapes, where every check of the content happens;
  // the same bytes then cannot fail on this one, which a rejected state thus leaves unchanged.
  // Loading in place keeps the buffers where a learner may have wrapped them.
  {
    Impl scratch;
    scratch.build(m.shared, m.b, m.seed, m.options);
    StateReader trial = r;
    Impl::transfer(trial, scratch);
    if (trial.remaining() != 0) {
      internal::corrupt_state(std::to_string(trial.remaining()) + " bytes after the last env");
    }
  }
  Impl::transfer(r, m);
}

const CoverageWorld& VecEnv::world(int env) const {
  if (env < 0 || env >= impl_->b) {
    throw std::out_of_range("VecEnv::world: env = " + std::to_string(env) + ", expected 0.." +
                            std::to_string(impl_->b - 1));
  }
  return impl_->worlds[static_cast<std::size_t>(env)];
}

}  // namespace fmea::env
