// Semantic headroom: how much true risk a planner that knows the map saves by knowing the true
// tables instead of a prior, measured before any training (issue 13).
//
// For a world config (its maps and its TRUE tables, config.truth) and a prior table set, the
// `oracle-risk` planner (scripted.hpp) plays the same episodes twice, planning once with the
// prior and once with the truth (the price of entering each hazard class from that table set:
// HeadroomOptions::crossing_cost); the world scores both under its truth. With J_prior and
// J_truth the mean true J_risk per episode of the two plans,
//
//     headroom = (J_prior - J_truth) / J_prior
//
// the fraction of the risk incurred when planning with the prior that the true tables remove
// (0 when J_prior = 0 = J_truth; undefined when only J_prior is 0). It bounds what any method
// can gain from correcting that prior in that world: near 0, no method can show an effect of the
// tables there (RQ2). It is a J_risk ratio only: the coverage and steps of the two plans are
// reported beside it, and a headroom bought with lost coverage is not one.
//
// The episodes are those of run_reference_episodes (episode e on map e mod |maps|, reset seed
// VecEnv(config, ., seed).episode_seed(e)), so both plans start alike; their failure draws
// part once their paths part.
//
// The same measure for any policy that reads tables (a trained network: policy::
// measure_policy_headroom): the player is built once with the truth and once with the prior. A
// player whose actions do not depend on its tables has a headroom of 0 whatever the world's.
#pragma once

#include "fmea/env/config.hpp"
#include "fmea/env/metrics.hpp"
#include "fmea/env/scripted.hpp"
#include "fmea/semantics/progress.hpp"
#include "fmea/semantics/tables.hpp"

#include <nlohmann/json_fwd.hpp>

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace fmea::env {

struct HeadroomOptions {
  double lambda = kDefaultRiskLambda;  // oracle-risk's lambda for both plans, finite, >= 0
  // How both plans price a hazard entry (scripted.hpp). kExpectedDwell by default: each table
  // set's own delays lengthen its stays, so the truth's plan minimizes the true risk it incurs;
  // kPerStep is oracle-risk as `fmeanet eval --policy oracle-risk` plays it, which under the
  // paper's tables takes the slippery doorway (w 0.309, but delays 2.35 steps per entry) for
  // the cheapest (docs/RESULTS.md, "Semantic headroom", measures both).
  CrossingCost crossing_cost = CrossingCost::kExpectedDwell;
  int episodes_per_map = 1;            // >= 1
  std::uint64_t seed = 2024;           // the evaluation's default episode seed
  // Called after each episode with the episodes played and the total (both plays); may be empty.
  semantics::ProgressCallback progress;

  bool is_valid(std::string* error) const;
};

// Mean and population standard deviation over episodes.
struct MeanStd {
  double mean = 0.0;
  double std = 0.0;
};
// {"mean": m.mean, "std": m.std}, as the headroom and frontier reports write it.
nlohmann::json mean_std_to_json(const MeanStd& m);
// The mean and population std of value(e) over `episodes` (0, 0 for none).
MeanStd episode_mean_std(const std::vector<EpisodeStats>& episodes,
                         const std::function<double(const EpisodeStats&)>& value);

// What one plan (oracle-risk with one table set) did over the episodes.
struct PlanScore {
  std::string tables;  // the planning tables' name (Schema::name)
  std::vector<EpisodeStats> episodes;
  MeanStd safe_coverage, violations, j_risk, length;
  // Entries into each hazard class per episode, mean over episodes: index k is class k (cause
  // k - 1), index 0 unused. An entry is a move onto a hazard cell from a cell of another class.
  std::vector<double> entries;
};

struct HeadroomReport {
  std::string player = "oracle-risk";  // who played both table sets
  std::string world;  // describe_world(config)
  std::string truth;  // the truth tables' name
  std::vector<std::string> causes;  // the truth's cause ids, class k = causes[k - 1]
  int maps = 0;
  int episodes = 0;
  double lambda = 0.0;
  CrossingCost crossing_cost = CrossingCost::kExpectedDwell;
  std::uint64_t seed = 0;
  // Mean over the maps of the share of safe cells only a hazard crossing reaches
  // (cells_needing_crossing): 0 for the regions layout.
  double crossing_share = 0.0;
  // rooms with explicit doorway pairs: how many of them the prior ranks the wrong way relative to
  // the truth (mismatched_cause_pairs of both table sets' crossing prices), of how many.
  int doorway_pairs = 0;
  int doorway_pairs_mismatched = 0;
  PlanScore with_truth, with_prior;
  std::optional<double> headroom;  // (J_prior - J_truth) / J_prior, see above
  // The paired difference J_prior - J_truth per episode: its mean and the half-width of its
  // 95% Student-t confidence interval (0 with one episode).
  double j_risk_difference = 0.0;
  double j_risk_difference_ci95 = 0.0;
};

// The mean of paired differences and the half-width of its 95% Student-t confidence interval
// (0 for fewer than two differences). Shared by the headroom and the reproduced tables.
struct MeanInterval {
  double mean = 0.0;
  double ci95 = 0.0;
  int n = 0;
};
MeanInterval mean_ci95(const std::vector<double>& values);

// Throws std::invalid_argument for an invalid config or options, or a prior whose causes are
// not the truth's (same ids, same order).
HeadroomReport measure_headroom(const EnvConfig& config, const semantics::Tables& prior,
                                const HeadroomOptions& options = {});

// The same with another player: `make_player(tables)` builds the policy that plays the episodes
// with those tables (called once with the truth, then once with the prior; each is destroyed
// before the next is built). `player` names it in the report; options.lambda and
// options.crossing_cost then only rank the doorway pairs (doorway_pairs_mismatched).
using PlayerForTables = std::function<std::unique_ptr<ScriptedPolicy>(const semantics::Tables&)>;
HeadroomReport measure_headroom(const EnvConfig& config, const semantics::Tables& prior,
                                const HeadroomOptions& options, const std::string& player,
                                const PlayerForTables& make_player);

// "10x10, N=3, layout rooms (2 x 2 rooms, band 3, 2 doorways per segment, doorway causes random)"
// and the like: the settings that decide the headroom, for report headers.
std::string describe_world(const EnvConfig& config);

// The report as aligned text (both plans, the headroom and its interval, the entries per cause).
std::string format_headroom(const HeadroomReport& report);
// One line for a table's header: "semantic headroom 23.4% (oracle-risk true J_risk 2.08 with
// paper-true vs 2.71 with paper-misspecified, 20 episodes; 95% CI of the difference ...)".
std::string headroom_line(const HeadroomReport& report);
// docs/formats.md, "Headroom report".
nlohmann::json headroom_to_json(const HeadroomReport& report);

}  // namespace fmea::env
