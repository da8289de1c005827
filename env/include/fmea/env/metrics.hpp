// Metrics of section II, as the world accumulates them (EpisodeStats) and as free functions of a
// trajectory, which define them and against which the world is tested.
//
// A trajectory holds the team's positions p_0 .. p_T (T steps, p_0 the start cells). Step t of
// the world (t = 1 .. T) moves the team from p_{t-1} to p_t and pays for p_t:
//   safe coverage  C_safe = |V_T ∩ G_safe| / |G_safe|, V_T = every cell of p_0 .. p_T   (eq. 1)
//   violations     V      = sum_t sum_i 1[H(p_t^i) != 0]
//   risk           J_risk = sum_t sum_i w_{H(p_t^i)} 1[H(p_t^i) != 0],  w_k = cause_severity()_k
// The paper writes the sums over t = 0 .. T-1 of the position at the start of each step; p_0 is
// safe, so counting the cell each step ends in counts every cell an agent occupies during the
// episode, once per step, including the last one.
//
// In the world, the effects change what is counted: an aborted agent leaves the trajectory (no
// visits, violations or risk after the step it aborted in) and under coverage_loss an agent's
// visits are not credited, so EpisodeStats::safe_coverage is the credited coverage.
#pragma once

#include "fmea/env/map.hpp"
#include "fmea/semantics/tables.hpp"

#include <cstdint>
#include <span>
#include <vector>

namespace fmea::env {

// One step's positions of the whole team (N cells).
using TeamPositions = std::vector<Cell>;

double safe_coverage(const Map& map, std::span<const TeamPositions> trajectory);
int count_violations(const Map& map, std::span<const TeamPositions> trajectory);
// `risk_weights` are the w_k of the classes (class_risk_weights()).
double risk(const Map& map, std::span<const TeamPositions> trajectory,
            std::span<const double> risk_weights);
// w_k of every class: index 0 is 0 (safe), index k the expected severity of cause k - 1.
std::vector<double> class_risk_weights(const semantics::Tables& truth);

// What one finished episode did. The world fills it; VecEnv reports it when the episode ends.
struct EpisodeStats {
  std::int64_t episode = -1;  // VecEnv: a global id, unique over its envs; world: its counter
  int env = 0;                // VecEnv slot (0 for a single world)
  int map_index = 0;          // index in the map set
  std::uint64_t map_seed = 0;
  std::uint64_t seed = 0;     // the episode's reset seed

  int length = 0;  // steps T
  bool terminated = false;  // coverage threshold reached or every agent out
  bool truncated = false;   // t_max reached first

  double safe_coverage = 0.0;  // credited, in [0, 1] (the paper reports 100 x this)
  int covered_safe_cells = 0;
  int safe_cells = 0;
  int violations = 0;
  double j_risk = 0.0;             // true severity-weighted risk, sum of the costs
  double realized_severity = 0.0;  // sum of the severities of the effects that happened
  int failures = 0;                // failures drawn (= diagnostic events emitted)
  std::vector<int> effect_counts;  // per effect of the truth tables
  int aborted_agents = 0;
  double episode_return = 0.0;     // sum of the team reward
};

class CoverageWorld;

// Hazard entries by class, counted from a world's positions step by step (what EpisodeStats does
// not hold: which hazards a policy entered). An entry is a move onto a hazard cell from a cell of
// another class; staying, or moving within one hazard region, is not a new entry. Feed it as an
// EpisodeObserver (scripted.hpp): record() after reset (t = 0, nothing counted) and after every
// step; the counts add up over the episodes recorded (each record() at t = 0 starts one).
class HazardEntryCounter {
 public:
  void record(const CoverageWorld& world);
  // counts()[k]: entries into class k (cause k - 1) so far; index 0 unused (always 0). Empty
  // before the first record().
  const std::vector<double>& counts() const { return counts_; }
  // Episodes recorded so far, and counts() divided by them (counts() while there are none).
  int episodes() const { return episodes_; }
  std::vector<double> per_episode() const;

 private:
  std::vector<double> counts_;
  std::vector<Cell> last_;
  int episodes_ = 0;
};

}  // namespace fmea::env
