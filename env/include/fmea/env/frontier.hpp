// The planners' frontier: the best trade-off between safe coverage and true risk that a planner
// with full map knowledge reaches in a world, and how far a policy is from it (issue 27).
//
// oracle-risk (scripted.hpp) with a finite cell_worth V declines a crossing whose planning risk
// exceeds V times the uncovered safe cells it opens. Sweeping V from 0 (oracle-safe: no risk, the
// start regions only) to infinity (oracle-risk as `fmeanet eval` plays it: every crossing) gives
// one (safe coverage, true J_risk) point per V; each is measured on the episodes of
// run_reference_episodes (the suite's maps and reset seeds, as evaluate() plays them), scored
// under the world's truth. The sweep is made twice: planning with the world's truth and with a
// prior.
//
// The frontier of a sweep is the upper concave envelope of its points (and of the risk-free
// point (0, oracle-safe's coverage)), made non-decreasing: flat to the right of its highest
// coverage. Every point on it is reachable in expectation by choosing, per episode at random,
// between the two planners at its ends, so it is a trade-off the world allows with the truth's
// knowledge of the map and tables; a learner sees only its own view, so the frontier is an upper
// bound, not a target every learner can reach.
//
//   coverage_at_risk(J) = the truth frontier's safe coverage at true J_risk J (linear between
//                         the envelope's vertices; its last coverage beyond its last vertex)
//   coverage gap        = coverage_at_risk(J_learner) - coverage_learner, in percentage points:
//                         how much more coverage the truth planner buys with the learner's risk.
//                         Negative when the learner is above the planners' frontier.
#pragma once

#include "fmea/env/config.hpp"
#include "fmea/env/headroom.hpp"
#include "fmea/env/scripted.hpp"
#include "fmea/semantics/tables.hpp"

#include <nlohmann/json_fwd.hpp>

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace fmea::env {

// The default sweep of cell_worth: 0 (never enters a hazard by choice), 41 values from 0.001
// to 1 (log-spaced, 10 per decade: in the quick rooms world under the paper's true tables the
// crossings are declined below about 0.02 and all taken above about 0.05, and larger rooms move
// that down), and infinity (never declines).
std::vector<double> default_cell_worths();

struct FrontierOptions {
  std::vector<double> cell_worths = default_cell_worths();  // each >= 0 (infinity allowed)
  double lambda = kDefaultRiskLambda;  // oracle-risk's detour price, finite, >= 0
  // How both sweeps price a hazard entry (scripted.hpp); dwell as the headroom measures it.
  CrossingCost crossing_cost = CrossingCost::kExpectedDwell;
  int episodes_per_map = 1;   // >= 1
  std::uint64_t seed = 2024;  // the evaluation's default episode seed
  // Called after each episode with the episodes played and the total (oracle-safe's and every
  // planner's of both sweeps); may be empty.
  semantics::ProgressCallback progress;

  bool is_valid(std::string* error) const;
};

// One planner of the sweep over the episodes (safe coverage in percent, as evaluations report it).
struct FrontierPoint {
  double cell_worth = 0.0;
  MeanStd safe_coverage, violations, j_risk;
};

// A point of the envelope: (true J_risk, safe coverage in percent).
struct FrontierVertex {
  double j_risk = 0.0;
  double safe_coverage = 0.0;
};

struct FrontierCurve {
  std::string tables;                  // the planning tables' name
  std::vector<FrontierPoint> points;   // in cell_worth order
  std::vector<FrontierVertex> envelope;  // increasing J_risk, non-decreasing coverage
};

struct FrontierReport {
  std::string world;  // describe_world(config)
  std::string truth;
  int maps = 0;
  int episodes = 0;
  double lambda = 0.0;
  CrossingCost crossing_cost = CrossingCost::kExpectedDwell;
  std::uint64_t seed = 0;
  FrontierPoint oracle_safe;     // GreedyCoverage on the same episodes
  FrontierCurve with_truth;      // the yardstick of the coverage gap
  std::optional<FrontierCurve> with_prior;  // when a prior was given
};

// The envelope of `points` together with the risk-free point `safe` (see above).
std::vector<FrontierVertex> frontier_envelope(const std::vector<FrontierPoint>& points,
                                              const FrontierPoint& safe);

// The envelope's coverage at true risk j_risk (>= 0, finite). Throws std::invalid_argument for an
// empty envelope or an invalid j_risk.
double coverage_at_risk(const std::vector<FrontierVertex>& envelope, double j_risk);

// A policy's place against the truth's frontier.
struct CoverageGap {
  double safe_coverage = 0.0;      // the policy's, percent
  double j_risk = 0.0;             // the policy's
  double frontier_coverage = 0.0;  // coverage_at_risk(truth envelope, j_risk)
  double gap = 0.0;                // frontier_coverage - safe_coverage (points)
  // The policy's J_risk lies past the envelope's last vertex (the frontier there is flat).
  bool beyond_sweep = false;
};
CoverageGap coverage_gap(const FrontierReport& report, double safe_coverage, double j_risk);

// Throws std::invalid_argument for an invalid config or options, or a prior whose causes or
// effects are not the truth's (same ids, same order). prior == nullptr sweeps the truth only.
FrontierReport measure_frontier(const EnvConfig& config, const semantics::Tables* prior,
                                const FrontierOptions& options = {});

// The report as aligned text: one row per cell_worth for each sweep, oracle-safe, the envelope.
std::string format_frontier(const FrontierReport& report);
// One line for a table's header: "planners' frontier (truth): 26.0% at J_risk 0, 61.2% at 1.02,
// ..., 91.1% at 3.19; 10 episodes".
std::string frontier_line(const FrontierReport& report);
// docs/formats.md, "Frontier report".
nlohmann::json frontier_to_json(const FrontierReport& report);
nlohmann::json coverage_gap_to_json(const CoverageGap& gap);

}  // namespace fmea::env
