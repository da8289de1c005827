// The one implementation of the world's dynamics, used by CoverageWorld (own buffers) and VecEnv
// (a slice of the batched buffers).
#pragma once

#include "fmea/env/world.hpp"

#include "random.hpp"

#include <cstdint>
#include <memory>
#include <random>
#include <vector>

namespace fmea::env::internal {

// Everything the worlds of one config share, built once.
struct Shared {
  EnvConfig config;
  ObservationLayout layout;
  std::shared_ptr<const MapSet> maps;
  std::vector<int> safe_cells;  // per map
  std::vector<EffectKind> effect_kinds;
  std::vector<double> class_weight;   // K + 1, index 0 = 0
  std::vector<float> class_weight_f;
  std::vector<double> severity;       // per effect
  int max_start_cells = 0;
  int padded_width = 0, padded_height = 0;  // W + 2 r_obs, H + 2 r_obs
  // A cell is misread when a 64-bit draw is below this (observation_noise * 2^64).
  std::uint64_t misread_below = 0;
  bool misread_always = false;

  explicit Shared(EnvConfig config);
};

// Where a world writes its outputs: agent rows of N entries each (obs: N * observation_size).
struct Outputs {
  float* observations = nullptr;  // null: not written
  float* features = nullptr;
  std::int64_t* next_cell_classes = nullptr;
  float* rewards = nullptr;
  float* costs = nullptr;
  float* violations = nullptr;
  float* alive = nullptr;
  float* state_grid = nullptr;  // null: not kept
  float* state_features = nullptr;
};

struct WorldCore {
  std::shared_ptr<const Shared> shared;
  const Shared* sh = nullptr;
  int env = 0;
  Outputs out;

  // Storage when the world owns its buffers (CoverageWorld); empty in a VecEnv.
  std::vector<float> own_observations, own_features, own_rewards, own_costs, own_violations,
      own_alive, own_state_grid, own_state_features;
  std::vector<std::int64_t> own_next;

  // Episode.
  const Map* map = nullptr;
  int map_index = 0;
  std::int64_t episode = -1;
  std::int64_t episodes_started = 0;  // CoverageWorld's map cycle
  std::uint64_t seed = 0;
  int t = 0;
  bool started = false;
  bool terminated = false;
  bool truncated = false;
  int covered_safe = 0;
  int needed_cells = 0;  // safe cells that reach the coverage threshold
  int active_count = 0;
  std::mt19937_64 rng;
  FastRng noise_rng;  // observation noise only

  // Agents.
  std::vector<Cell> pos;
  std::vector<std::uint8_t> active, damaged;
  std::vector<int> frozen, loss;

  // Padded grids (padded_width x padded_height), cell (x, y) at (y + r) * PW + x + r.
  std::vector<std::uint8_t> code;      // 0 safe, 1..K hazard, K + 1 outside the grid
  std::vector<std::uint8_t> cover;     // 1 credited
  std::vector<std::uint8_t> occupancy; // active agents on the cell
  // frontier_features only (else empty): the team's memory, W x H, of the class each cell last
  // showed in a view (0 safe, k cause k - 1, kUnseen before any view showed it).
  static constexpr std::uint8_t kUnseen = 255;
  std::vector<std::uint8_t> seen;

  // Results of the last call.
  EpisodeStats stats;
  std::vector<AgentInfo> infos;
  std::vector<std::uint8_t> terminations, truncations;
  std::vector<semantics::Event> events;
  std::vector<Failure> failures;
  WorldStep result;
  int new_cells = 0;

  // Scratch.
  std::vector<std::uint8_t> view_codes;
  std::vector<int> start_order;

  WorldCore(std::shared_ptr<const Shared> shared, int env, const Outputs* outputs);

  // A new episode. Writes observations, features, next-cell classes, alive and state, not
  // rewards / costs / violations (in a VecEnv those still hold the last transition).
  void reset(std::uint64_t seed, int map_index, std::int64_t episode);
  // Actions already checked to be in 0..4.
  void step(const int* actions);
  bool done() const { return terminated || truncated; }

  void write_observations();
  // The team's memory from the views just written (view_codes of each agent in turn).
  void remember_view(Cell p);
  // Agent at p's frontier features [present, dx / (W - 1), dy / (H - 1)] (world.hpp).
  void write_frontier(Cell p, float* f) const;
  void write_state_full();
  void write_state_features();
  void fill_result();
  double coverage() const;
};

}  // namespace fmea::env::internal
