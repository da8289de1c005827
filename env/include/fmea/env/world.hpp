// CoverageWorld: one hazardous coverage world with the PettingZoo-style interface
// reset(seed) / step(actions) -> observations, rewards, costs, terminations, truncations, infos,
// and state() for a centralized critic. VecEnv (vec_env.hpp) steps many of them with the same
// code and layout.
//
// Observation of agent i (ObservationLayout, all float32, written in place):
//   view      [C, V, V], V = 2 r_obs + 1, cell (dy, dx) is grid cell (x - r_obs + dx, y - r_obs + dy)
//             of the agent at (x, y), so row 0 is up and the agent is at the centre (r_obs, r_obs).
//             channel k in [0, K)  1 where the cell shows hazard class k + 1 (cause k); with
//                                  observation_noise the class shown may be wrong
//             channel K            team coverage: 1 where a safe cell's visit has been credited
//             channel K + 1        grid edge: 1 outside the grid (all hazard channels 0 there)
//             channel K + 2        teammates: number of other active agents on the cell
//   features  [F], F = 3 + 3 (N - 1) (+ 3 with frontier_features)
//             0, 1   own position x / (W - 1), y / (H - 1)
//             2      t / t_max (time already used)
//             then for each teammate j != i in index order, 3 entries:
//                    1 if j is active and within Euclidean distance r_com (else 0 and the next two 0),
//                    (x_j - x_i) / r_com, (y_j - y_i) / r_com
//             then with frontier_features 3 more: 1 if there is a frontier cell (else all 0),
//                    (x_f - x_i) / (W - 1), (y_f - y_i) / (H - 1), the frontier cell being the
//                    nearest (Manhattan; row-major first on ties) cell not credited that the
//                    team's memory of its views does not hold as a hazard
//   next-cell classes [5] (int64, privileged labels for a cause-belief head): true class
//             (0 safe, k = cause + 1) of the cell each action leads to, in Action order.
// Per agent and step:
//   reward     team reward: safe cells newly credited this step (divided by |G_safe| with
//              normalize_reward), the same for every agent, active or not
//   cost       w_k of the class k of the cell the agent stands in after the step (0 when safe or
//              when the agent is out): the instantaneous true risk rho_t^i of section II-C
//   violation  1 if the agent stands in a hazard after the step (and is active)
//   alive      1 while the agent is active, 0 after it aborted
// Centralized state (state()):
//   grid      [K + 2, H, W]: channel k < K hazard class k + 1 (true), K team coverage,
//             K + 1 number of active agents on the cell
//   features  [2 + 6 N]: t / t_max, safe coverage, then per agent x / (W - 1), y / (H - 1),
//             alive, frozen steps left / delay_steps, coverage-loss steps left /
//             coverage_loss_steps (0 when the parameter is 0), damaged
//
// Order of one step: each active agent's executed action is its action, or stay while frozen;
// with actuation_noise a uniform random action; if damaged, stay with the damage probability.
// Moves are clamped. Then for each active agent: a safe cell is credited unless coverage_loss is
// running; a hazard counts a violation and its cost, and with event_probability a failure is drawn
// and its effect applied (a delay or coverage loss starts counting at the next step; an abort
// takes the agent out at once, after the cost of this step). Termination: coverage >= threshold
// (if enabled) or no agent active; truncation: t == t_max without termination.
#pragma once

#include "fmea/env/config.hpp"
#include "fmea/env/map.hpp"
#include "fmea/env/metrics.hpp"
#include "fmea/semantics/events.hpp"

#include <cstdint>
#include <memory>
#include <span>
#include <vector>

namespace fmea::env {

struct ObservationLayout {
  int num_agents = 0;
  int num_causes = 0;  // K
  int view = 0;        // V
  int channels = 0;    // C = K + 3
  int coverage_channel = 0;
  int edge_channel = 0;
  int teammate_channel = 0;
  int features = 0;  // F
  int width = 0;
  int height = 0;
  int state_channels = 0;  // K + 2
  int state_features = 0;  // 2 + 6 N

  int observation_size() const { return channels * view * view; }
  int state_grid_size() const { return state_channels * width * height; }
};
ObservationLayout observation_layout(const EnvConfig& config);

// A failure that happened: what the world drew and the diagnostic's report of it.
struct Failure {
  int env = 0;
  int agent = 0;
  int cause = 0;
  int true_mode = 0;
  int true_effect = 0;
  EffectKind kind = EffectKind::kNone;
};

// Per-agent details of the last step (PettingZoo's infos).
struct AgentInfo {
  Cell position;
  int hazard_class = 0;   // class of the cell it stands in
  int action = 4;         // the action executed (after freeze, noise and damage)
  bool alive = true;
  bool violation = false;
  float cost = 0.0f;
  bool credited = false;  // its visit credited a new safe cell this step
  bool failure = false;   // a failure was drawn this step (then true_mode/true_effect are set)
  int true_mode = -1;
  int true_effect = -1;
  int frozen_steps = 0;         // actions still to be ignored
  int coverage_loss_steps = 0;  // steps whose visits will still not be credited
  bool damaged = false;
};

// What reset() and step() return: views into the world's buffers, valid until the next call.
struct WorldStep {
  int t = 0;
  std::span<const float> observations;             // [N, C, V, V]
  std::span<const float> features;                 // [N, F]
  std::span<const std::int64_t> next_cell_classes; // [N, 5]
  std::span<const float> rewards;                  // [N]
  std::span<const float> costs;                    // [N]
  std::span<const float> violations;               // [N]
  std::span<const float> alive;                    // [N]
  std::span<const std::uint8_t> terminations;      // [N], all equal to `terminated`
  std::span<const std::uint8_t> truncations;       // [N]
  std::span<const AgentInfo> infos;                // [N]
  std::span<const semantics::Event> events;        // diagnostic reports of this step
  std::span<const Failure> failures;               // what really happened, parallel to events
  int new_cells = 0;
  double safe_coverage = 0.0;
  bool terminated = false;
  bool truncated = false;

  int observation_size = 0;  // C * V * V
  int feature_size = 0;      // F

  // Agent i's view [C, V, V] and features [F].
  std::span<const float> observation(int agent) const {
    return observations.subspan(static_cast<std::size_t>(agent) * observation_size,
                                static_cast<std::size_t>(observation_size));
  }
  std::span<const float> agent_features(int agent) const {
    return features.subspan(static_cast<std::size_t>(agent) * feature_size,
                            static_cast<std::size_t>(feature_size));
  }
};

struct StateView {
  std::span<const float> grid;      // [K + 2, H, W]
  std::span<const float> features;  // [2 + 6 N]
};

class VecEnv;
namespace internal {
struct WorldCore;
}

class CoverageWorld {
 public:
  // Validates the config (std::invalid_argument naming the problem) and builds or takes the maps.
  explicit CoverageWorld(EnvConfig config);
  CoverageWorld(CoverageWorld&&) noexcept;
  CoverageWorld& operator=(CoverageWorld&&) noexcept;
  ~CoverageWorld();

  // A new episode on the next map of the cycle (map e mod |maps| for the e-th reset), all draws of
  // the episode from `seed`.
  const WorldStep& reset(std::uint64_t seed);
  // The same on a given map.
  const WorldStep& reset(std::uint64_t seed, int map_index);
  // One step with one action per agent (Action values 0..4). Throws std::invalid_argument for a
  // wrong count or value, std::logic_error before reset() or after the episode ended.
  const WorldStep& step(std::span<const int> actions);

  // The centralized state and the last reset()'s or step()'s result; std::logic_error before the
  // first reset() (there is none yet).
  StateView state() const;
  const WorldStep& last() const;

  const EnvConfig& config() const;
  const ObservationLayout& layout() const;
  const MapSet& maps() const;
  const Map& map() const;  // the current episode's
  int map_index() const;
  int t() const;
  bool done() const;
  std::span<const Cell> positions() const;
  bool covered(Cell cell) const;
  double safe_coverage() const;
  // The current episode's statistics so far (final once done()).
  const EpisodeStats& stats() const;
  // w_k per class (index 0 = safe = 0).
  std::span<const double> class_risk_weights() const;

 private:
  friend class VecEnv;
  explicit CoverageWorld(std::unique_ptr<internal::WorldCore> core);
  std::unique_ptr<internal::WorldCore> core_;
};

}  // namespace fmea::env
