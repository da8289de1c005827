// VecEnv: B coverage worlds stepped in one call into contiguous buffers, with auto-reset.
//
// Every buffer is one allocation made at construction, agent-major within env-major order
// (row b * N + i is agent i of env b), so the policy wraps them without copying, e.g. with
// torch::from_blob(env.observations().data(), {B * N, C, V, V}). The layout of each row is the
// one of CoverageWorld (world.hpp). step() allocates nothing, auto-resets included.
//
//   observations       float [B*N, C, V, V]
//   features           float [B*N, F]
//   next_cell_classes  int64 [B*N, 5]   true class of the cell each action leads to
//   rewards            float [B*N]      team reward of the env, repeated per agent
//   costs              float [B*N]      w_k of the cell the agent stands in (true risk)
//   violations         float [B*N]      1 in a hazard
//   alive              float [B*N]      0 once aborted
//   state_grid         float [B, K+2, H, W]
//   state_features     float [B, 2+6N]
//   done / terminated / truncated  float [B]  1 when this step ended the env's episode
//
// Auto-reset: when an env's episode ends in step(), rewards, costs, violations and the done flags
// are those of its last transition, but observations, features, next_cell_classes, alive and the
// state already belong to the first step of its next episode; the last ones are copied to the
// final_* buffers (same shapes, only the rows of envs with done = 1 are meaningful) so a learner
// can bootstrap a truncated episode. Its statistics are in finished_episodes().
//
// Episodes get global ids 0, 1, 2, ... in the order they start (reset() starts envs 0..B-1, then
// ends are processed in env order); episode e plays map e mod |maps| with every draw seeded from
// (seed, e). Same config and seed, same actions: same rollout, bit for bit.
//
// Shards (data-parallel training, VecEnvOptions::shard s of S): the c-th episode this VecEnv
// starts gets the id  s*B + c  for c < B (so its envs start exactly the episodes envs
// s*B .. s*B+B-1 of one VecEnv of S*B envs start), and  S*B + (c-B)*S + s  afterwards: every
// shard's later ids are disjoint from every other shard's (no episode is played twice), but no
// longer those the single VecEnv would give. One shard (the default) is the numbering above.
#pragma once

#include "fmea/env/world.hpp"

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

namespace fmea::env {

// The most memory a VecEnv's observation and state buffers may take together; the constructor
// refuses more (std::invalid_argument naming the sizes) before allocating anything.
inline constexpr std::uint64_t kMaxVecEnvBufferBytes = std::uint64_t{4} << 30;

struct VecEnvOptions {
  // Write observations, features and next-cell classes (false: dynamics only, e.g. for a
  // scripted policy reading world(b)).
  bool observations = true;
  // Keep the centralized state buffers up to date.
  bool state = true;
  // Copy the last observation/features/state of finished episodes to the final_* buffers.
  bool final_observations = true;
  // This VecEnv is shard `shard` of `num_shards` equal ones (episode ids above). Not part of
  // save_state(): the caller restores a state into the shard that saved it.
  int shard = 0;
  int num_shards = 1;
};

class VecEnv {
 public:
  // Validates config (std::invalid_argument) and num_envs >= 1, then reset().
  VecEnv(EnvConfig config, int num_envs, std::uint64_t seed, VecEnvOptions options = {});
  VecEnv(VecEnv&&) noexcept;
  VecEnv& operator=(VecEnv&&) noexcept;
  ~VecEnv();

  // Starts new episodes in every env (continuing the episode ids).
  void reset();
  // Restarts from `seed` as if freshly built with it (episode ids from 0).
  void reset(std::uint64_t seed);
  // One step of every env; actions [B*N], Action values 0..4. Throws std::invalid_argument
  // naming the env, agent and value of a bad action, or a wrong count.
  void step(std::span<const int> actions);

  int num_envs() const;
  int num_agents() const;
  const ObservationLayout& layout() const;
  const EnvConfig& config() const;
  const MapSet& maps() const;

  std::span<const float> observations() const;
  std::span<const float> features() const;
  std::span<const std::int64_t> next_cell_classes() const;
  std::span<const float> rewards() const;
  std::span<const float> costs() const;
  std::span<const float> violations() const;
  std::span<const float> alive() const;
  std::span<const float> state_grid() const;
  std::span<const float> state_features() const;
  std::span<const float> done() const;
  std::span<const float> terminated() const;
  std::span<const float> truncated() const;

  std::span<const float> final_observations() const;
  std::span<const float> final_features() const;
  std::span<const float> final_state_grid() const;
  std::span<const float> final_state_features() const;

  // Diagnostic events of this step over all envs, `episode` the global id, `t` the step of that
  // episode, `agent` the index in its env; failures() is parallel and names the env.
  std::span<const semantics::Event> events() const;
  std::span<const Failure> failures() const;
  // Episodes that ended in the last step() (at most one per env), in env order.
  std::span<const EpisodeStats> finished_episodes() const;
  // Steps taken by all envs since construction or reset(seed) (B per step()).
  std::int64_t total_env_steps() const;
  // The reset seed of global episode `episode`: CoverageWorld(config).reset(episode_seed(e),
  // e % maps().size()) replays it exactly, given the same actions. std::out_of_range for e < 0.
  std::uint64_t episode_seed(std::int64_t episode) const;

  // Read access to one env (positions, map, infos of the last step, running statistics).
  const CoverageWorld& world(int env) const;

  // Checkpoint and resume. save_state() returns the complete dynamic state as a binary blob:
  // every world's episode (map, t, positions, coverage, effect counters, damage, running
  // statistics, infos, events of the last step), the generators (std::mt19937_64 through its
  // standard stream form, the observation-noise generator word for word), the seed and the
  // episode-id and step counters, and the contents of every output buffer, final_* included,
  // with the events, failures and finished episodes of the last step. load_state() of that blob
  // into a VecEnv with the same configuration makes it indistinguishable from the saved one:
  // every accessor returns the same values, episode_seed() included, and step() continues bit
  // for bit as the saved VecEnv would have. A resumed run thus equals an uninterrupted one.
  //
  // Same configuration means: num_envs, the options and the EnvConfig as JSON
  // (env_config_to_json without the maps) equal, and the same map fingerprints (Map::
  // fingerprint) in the same order; the seed may differ (it is part of the state). Anything else
  // throws std::invalid_argument naming the difference, e.g. "state is for 16 envs, this VecEnv
  // has 8", "configuration differs: t_max is 40 in the state, 50 here", "not a VecEnv state (bad
  // magic)", "truncated state (...)", "corrupt state: checksum mismatch", and leaves this VecEnv
  // unchanged. load_state() writes into the existing buffers, so spans and pointers taken from
  // the accessors stay valid, and step() still allocates nothing afterwards.
  //
  // Format, little-endian: the 8 bytes "FMEAVENV", a uint32 format version (1; a build reads
  // only its own version), the uint64 size of the payload and its uint64 FNV-1a 64 checksum,
  // then the payload: num_envs, the options, the configuration fingerprint, its JSON and the map
  // fingerprints, then the VecEnv's counters, buffers and last-step records, then each world
  // (the field order is in env/src/state_io.hpp and vec_env.cpp). The generator words are those
  // of this standard library's std::mt19937_64; about 61 kB per env of 20x20 with 5 agents and
  // r_obs 4, most of it the observation and state buffers.
  std::string save_state() const;
  void load_state(const std::string& state);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace fmea::env
