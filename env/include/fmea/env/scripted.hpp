// Scripted policies: reference policies for evaluation and the headroom measurement, baselines
// for rendering and tests. Not learners; none needs LibTorch.
//
// RandomPolicy   uniform actions from its own seeded generator.
// GreedyCoverage the `oracle-safe` reference: it knows the true map; each active agent walks a
//                shortest path through safe cells to the nearest uncovered safe cell that no
//                lower-indexed agent has claimed this step (ties broken by action order), and
//                stays when none is left. It never enters a hazard by choice (noise or frozen
//                steps aside), so with no noise it covers the map without violations, and it
//                never reaches a safe cell that only a hazard crossing leads to.
// OracleRisk     the `oracle-risk` reference: full map knowledge like GreedyCoverage, but it plans
//                by cost instead of steps: entering a cell of class k costs 1 + lambda * w_k,
//                where w_k = sum_m P(m|k) sum_e P(e|m) s_e is the expected severity of cause k
//                under a GIVEN table set (the world's truth, or a prior: the planner's belief,
//                scored by the world under its truth). Each agent follows the cheapest path
//                (Dijkstra) to the cheapest-to-reach uncovered safe cell no lower-indexed agent
//                claimed this step, so it crosses a hazard when every alternative costs more, and
//                of two crossings takes the one of lower steps + lambda * summed w_k. It plans
//                one target at a time (greedy, like GreedyCoverage), not a whole tour.
//                lambda prices detours, never coverage: with the default cell_worth (infinite)
//                it takes every crossing that leads to an uncovered cell. A finite cell_worth V
//                (expected severity one covered cell is worth) lets it decline: a target t
//                whose cheapest path carries planning risk R(t) (the summed prices of the
//                hazard cells it enters) is taken only when R(t) <= V * G(t) / (1 + k), G(t)
//                the uncovered safe cells of t's safe region (the 4-connected safe cells around
//                t, a room in the rooms layout), which reaching t opens to risk-free coverage,
//                and k the teammates already in that region or crossing to it (chosen this
//                step by a lower-indexed agent): they share what is left of it.
//                Targets of the agent's own safe region (R = 0) are always taken; V = 0 plans
//                like oracle-safe, and sweeping V traces the planners' frontier (frontier.hpp).
//                An agent on a hazard cell with no target worth its risk walks to the cheapest
//                safe cell (staying would draw failures again).
// LocalGreedy    the `local-greedy` reference: each agent sees only its own observation (view
//                and features, world.hpp). It walks a shortest path through cells its view shows
//                safe (in the grid, no hazard channel set) to the nearest visible uncovered safe
//                cell without a teammate on it; when there is none it explores: it keeps a
//                heading while the cell ahead is visibly safe, and turns (seeded draw per agent)
//                to a uniformly chosen safe neighbour, not back when it can, when blocked or with
//                probability kTurnProbability per step. It enters a visible hazard only when no
//                other move exists: standing in a hazard (noise), it takes the shortest way out
//                within its view; staying is always possible on a safe cell.
//
// run_reference_episodes plays a scripted policy on an evaluation suite's world config, the
// same episodes (map and seed) that a VecEnv of that config and seed starts first, so a
// reference policy and a learned one are compared on identical starts and draws.
#pragma once

#include "fmea/env/world.hpp"
#include "fmea/semantics/progress.hpp"
#include "fmea/semantics/tables.hpp"

#include <cstdint>
#include <functional>
#include <limits>
#include <memory>
#include <random>
#include <span>
#include <string_view>
#include <vector>

namespace fmea::env {

class RandomPolicy {
 public:
  explicit RandomPolicy(std::uint64_t seed) : rng_(seed) {}
  void act(std::span<int> actions);

 private:
  std::mt19937_64 rng_;
};

// What the episode runner and the command line drive: a policy that acts for every agent of a
// world. act() allocates nothing.
class ScriptedPolicy {
 public:
  virtual ~ScriptedPolicy() = default;
  // A new episode begins in `world` (already reset with `seed`).
  virtual void begin_episode(const CoverageWorld& /*world*/, std::uint64_t /*seed*/) {}
  // One action per agent of `world`.
  virtual void act(const CoverageWorld& world, std::span<int> actions) = 0;
};

class GreedyCoverage : public ScriptedPolicy {
 public:
  // Buffers sized for the config's grid and team; act() allocates nothing.
  explicit GreedyCoverage(const EnvConfig& config);
  void act(const CoverageWorld& world, std::span<int> actions) override;

 private:
  int width_ = 0, height_ = 0;
  std::vector<int> distance_, queue_, first_action_;
  std::vector<std::uint8_t> claimed_;
};

// lambda of OracleRisk: the steps of detour the planner pays to avoid one unit of expected
// severity. Under the paper's true tables w_k is 0.31..0.61, so one step in a hazard weighs as
// 16..31 steps of detour: longer than the detours around the generator's hazard regions (4-16
// cells) mostly are, so on today's maps, where every safe cell is reachable through safe cells,
// oracle-risk stays close to oracle-safe; and when a crossing is needed the w_k of two causes
// differ by many steps (0.1 in w_k is 5 steps), so the cheaper cause wins over most differences
// in path length.
inline constexpr double kDefaultRiskLambda = 50.0;
// OracleRisk's default cell_worth: every crossing is worth taking (the planner of issue 13).
inline constexpr double kNeverDecline = std::numeric_limits<double>::infinity();

// How oracle-risk prices entering a hazard cell of class k (its Dijkstra edge cost is
// 1 + lambda * price_k):
//   kPerStep       w_k, the expected severity of one step there (class_risk_weights): the
//                  planner assumes it leaves the cell on the next step.
//   kExpectedDwell w_k * E[steps in the cell], E = (1 - q_k)^-D with q_k = event_probability *
//                  P(delay | k) under the planning tables (delay = the effects whose kind is
//                  kDelay), D = effects.delay_steps: each delay freezes the agent D more steps,
//                  each of them drawing again, so a stay ends after D delay-free draws in a row
//                  (or at once if the entry draw is delay-free). The true risk an entry incurs,
//                  were the tables true; aborts (which end the stay) and damage (which slows
//                  the way out) are left out.
enum class CrossingCost { kPerStep, kExpectedDwell };
// "step", "dwell".
std::string_view to_string(CrossingCost cost);
// Parses those names; throws std::invalid_argument naming the accepted ones.
CrossingCost parse_crossing_cost(std::string_view name);
// The price of each class (index 0 safe = 0, K + 1 entries) under `tables` in the world of
// `config`, for OracleRisk's class-weights constructor. Throws std::invalid_argument unless the
// tables have the world's causes and effects (same ids, same order).
std::vector<double> crossing_prices(const EnvConfig& config, const semantics::Tables& tables,
                                    CrossingCost cost);

class OracleRisk : public ScriptedPolicy {
 public:
  // Plans with the w_k of `planning_tables` (Tables::cause_severity), whose causes must be the
  // world's hazard classes (as many as config.truth's); lambda >= 0 and finite; cell_worth >= 0
  // (infinity: never decline). Throws std::invalid_argument naming the problem.
  OracleRisk(const EnvConfig& config, const semantics::Tables& planning_tables,
             double lambda = kDefaultRiskLambda, double cell_worth = kNeverDecline);
  // The same with the per-class weights given directly: index 0 is the safe class (0), index k
  // the weight of class k (class_risk_weights() form), K + 1 entries, each >= 0.
  OracleRisk(const EnvConfig& config, std::vector<double> class_weights,
             double lambda = kDefaultRiskLambda, double cell_worth = kNeverDecline);
  void act(const CoverageWorld& world, std::span<int> actions) override;

  std::span<const double> class_weights() const { return class_weights_; }
  double lambda() const { return lambda_; }
  double cell_worth() const { return cell_worth_; }

 private:
  struct Entry {
    double cost;
    std::uint32_t order;  // push order: equal costs pop first-in first-out, as a BFS
    int cell;
  };
  // With a finite cell_worth: each safe cell's region label and each region's uncovered cells.
  void count_uncovered_regions(const CoverageWorld& world);
  int width_ = 0, height_ = 0;
  double lambda_ = 0.0;
  double cell_worth_ = kNeverDecline;
  std::vector<double> class_weights_, step_cost_;  // per class: w_k and 1 + lambda w_k
  std::vector<double> cost_, risk_;  // per cell: path cost, and the path's summed w_k
  std::vector<int> region_, region_uncovered_, region_team_, region_queue_;
  std::vector<int> first_action_;
  std::vector<std::uint8_t> claimed_, done_;
  std::vector<Entry> heap_;
};

class LocalGreedy : public ScriptedPolicy {
 public:
  static constexpr double kTurnProbability = 0.05;

  // Buffers sized for the config's view and team; act() allocates nothing. `seed` seeds each
  // agent's own exploration generator (together with the episode seed in begin_episode).
  LocalGreedy(const EnvConfig& config, std::uint64_t seed);
  // Re-seeds agent i's generator from (seed, episode seed, i) and resets the headings.
  void begin_episode(const CoverageWorld& world, std::uint64_t episode_seed) override;
  // Reads only world.last().observations and features (the overload below).
  void act(const CoverageWorld& world, std::span<int> actions) override;
  // Agent i's action from its view [C, V, V] and features [F] alone: observations [N, C, V, V],
  // features [N, F] (WorldStep's or a VecEnv's rows of one env), one action per agent.
  void act(std::span<const float> observations, std::span<const float> features,
           std::span<int> actions);

 private:
  int act_one(int agent, std::span<const float> view);
  int num_causes_ = 0, view_ = 0, radius_ = 0, coverage_channel_ = 0, edge_channel_ = 0,
      teammate_channel_ = 0, num_agents_ = 0;
  std::uint64_t seed_ = 0;
  std::vector<std::mt19937_64> rngs_;
  std::vector<int> heading_;
  std::vector<int> distance_, queue_, first_action_;
};

// The reference policies by name.
enum class ReferencePolicy { kOracleSafe, kOracleRisk, kLocalGreedy };
// "oracle-safe", "oracle-risk", "local-greedy".
std::string_view to_string(ReferencePolicy policy);
// Parses those names; throws std::invalid_argument naming the accepted ones.
ReferencePolicy parse_reference_policy(std::string_view name);

struct ReferenceOptions {
  ReferencePolicy policy = ReferencePolicy::kOracleSafe;
  // oracle-risk: the tables whose w_k it plans with; nullptr = the world's truth.
  const semantics::Tables* planning_tables = nullptr;
  double lambda = kDefaultRiskLambda;  // oracle-risk
  double cell_worth = kNeverDecline;   // oracle-risk: expected severity one covered cell is worth
  CrossingCost crossing_cost = CrossingCost::kPerStep;  // oracle-risk
  std::uint64_t seed = 0;              // local-greedy's exploration
};
std::unique_ptr<ScriptedPolicy> make_reference_policy(const EnvConfig& config,
                                                      const ReferenceOptions& options);

// Plays episodes_per_map * |maps| episodes of `config` (maps_for(config)) one after the other:
// episode e on map e mod |maps| with reset seed VecEnv(config, ., seed).episode_seed(e), each
// until it ends, `policy` acting. Returns their statistics in episode order, with `env` = e
// (the VecEnv slot that would play it first) and `episode` = e.
std::vector<EpisodeStats> run_reference_episodes(const EnvConfig& config, int episodes_per_map,
                                                 std::uint64_t seed, ScriptedPolicy& policy);
// The same, calling `observer(world, e)` after episode e's reset (world.t() == 0) and after each
// of its steps: to count what the statistics do not hold (which hazards were entered).
using EpisodeObserver = std::function<void(const CoverageWorld& world, int episode)>;
// An observer that counts finished episodes into `*done` and reports `(*done, total)` to
// `progress` after each (nothing when progress is empty); chained before `then` if given.
EpisodeObserver counting_observer(const semantics::ProgressCallback& progress,
                                  long long* done, long long total,
                                  EpisodeObserver then = {});
std::vector<EpisodeStats> run_reference_episodes(const EnvConfig& config, int episodes_per_map,
                                                 std::uint64_t seed, ScriptedPolicy& policy,
                                                 const EpisodeObserver& observer);
// Episode `episode` of run_reference_episodes(config, ., seed, policy) alone: the same map
// (episode mod |maps|), reset seed and so, for a policy that starts each episode afresh, the same
// play (observed as above). Throws std::invalid_argument for a negative episode.
EpisodeStats run_reference_episode(const EnvConfig& config, std::uint64_t seed, int episode,
                                   ScriptedPolicy& policy, const EpisodeObserver& observer = {});

}  // namespace fmea::env
