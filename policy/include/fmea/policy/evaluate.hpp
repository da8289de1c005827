// Deployment and evaluation: the policy frozen, the semantics (for fmea-net) still calibrating
// from the diagnostic events seen at test time (section III, "Online Calibration and
// Deployment-Time Adaptation").
//
// Suites (Table I):
//   ID  the training maps (seed base 123), no noise
//   UM  held-out maps (held-out split `heldout_split`, default 0), no noise
//   PM  the training maps under a mis-specified prior, by one of two deployment protocols
//       (docs/reproduce.md):
//         "trained"  mis-specified from the start: the method was trained with the wrong prior
//                    and deploys the tables it ended training with (fmea-net: its calibrated
//                    tables, still calibrating; static-fmea: the prior it was given)
//         "shift"    the method was trained with the right prior; at deployment its tables are
//                    replaced by `prior` (default the paper's mis-specified prior); fmea-net
//                    recalibrates from it, static-fmea keeps it
//   SN  the training maps with observation and actuation noise
// Each map of the suite is played for `episodes_per_map` episodes, all in parallel worlds; that
// is one round of a deployment of `deployment_rounds` rounds, played one after the other with
// the tables (and fmea-net's calibration buffer) carried from round to round, nothing reset.
//
// Reference policies (env/scripted.hpp: oracle-safe, oracle-risk, local-greedy) are evaluated on
// the same suites and episodes by evaluate_reference(), which needs no network: the world is the
// training config's, as for a checkpoint.
#pragma once

#include "fmea/env/headroom.hpp"
#include "fmea/semantics/progress.hpp"
#include "fmea/env/metrics.hpp"
#include "fmea/env/scripted.hpp"
#include "fmea/policy/config.hpp"
#include "fmea/policy/networks.hpp"
#include "fmea/policy/semantics_state.hpp"

#include <nlohmann/json_fwd.hpp>

#include <cstdint>
#include <memory>
#include <optional>
#include <random>
#include <span>
#include <string>
#include <vector>

namespace fmea::policy {

struct EvalOptions {
  std::string suite = "ID";  // ID, UM, PM, SN
  int num_maps = 10;         // test maps of the suite (the first num_maps of its map set)
  int heldout_split = 0;     // UM: which held-out map set (env::held_out_seed_base)
  int episodes_per_map = 1;
  std::uint64_t seed = 2024;
  bool greedy = false;               // argmax actions instead of sampling
  std::string prior = "";            // PM: tables given to the method ("" = paper-misspecified)
  double observation_noise = 0.1;    // SN
  double actuation_noise = 0.1;      // SN
  int calibrate_every = 64;          // steps between test-time calibration updates (fmea-net)
  double calib_max_step = 0.0;       // test-time bound of one calibration step (0 = as trained)
  int t_max = 0;                     // 0 = the training config's
  std::string deployment = "trained";  // PM: "trained" or "shift" (above); others: "trained"
  int deployment_rounds = 1;           // rounds of every map, calibration carried across them
  // Called as episodes finish with the episodes played and the total (every round's; for
  // measure_policy_headroom both plays'); may be empty. Not part of the report's options.
  semantics::ProgressCallback progress;

  bool is_valid(std::string* error) const;
};

struct MetricSummary {
  double mean = 0.0;
  double std = 0.0;  // population standard deviation over episodes
};

// What a reference policy was run with (the report's "reference" object).
struct ReferenceRun {
  env::ReferencePolicy policy = env::ReferencePolicy::kOracleSafe;
  std::string tables;  // oracle-risk: the planning tables (file or preset) as given or defaulted
  double lambda = env::kDefaultRiskLambda;  // oracle-risk
};

// One round of a deployment: its episodes' means and the tables' error at its end.
struct DeploymentRound {
  int round = 0;
  double safe_coverage = 0.0;  // percent
  double violations = 0.0;
  double true_risk = 0.0;
  double max_error_to_truth = 0.0;  // of the tables the method holds at the round's end
  double total_kl_to_truth = 0.0;
};

struct EvalResult {
  EvalOptions options;  // what was run
  std::string suite;
  std::string method;   // the trained method, or the reference policy's name
  std::optional<ReferenceRun> reference;  // set for a reference policy
  std::vector<env::EpisodeStats> episodes;  // round by round
  std::vector<DeploymentRound> rounds;      // one per deployment round
  std::string deployed_tables;              // where the tables it started from came from
  MetricSummary safe_coverage;  // in percent (the paper's G_safe in [0, 100])
  MetricSummary violations;
  MetricSummary true_risk;      // J_risk
  MetricSummary realized_severity;
  MetricSummary length;
  CalibrationStep calibration;  // distances of the final tables
  semantics::Tables final_tables;
};

// Runs the suite with the network frozen. `start` are the tables the method ended training with
// (the checkpoint's); PM with deployment "shift" replaces them by the prior. They keep
// calibrating, anchored to where the deployment started, when config.calibrate is set
// (fmea-net).
EvalResult evaluate(ActorCritic& net, const TrainConfig& config, const semantics::Tables& start,
                    const EvalOptions& options);

// The world a suite plays: make_env_config(config) with the suite's maps (the first num_maps of
// the training or held-out set, or of config.map_file), noise (SN) and t_max. Throws
// std::invalid_argument for invalid options, a config train would refuse (TrainConfig::is_valid)
// or a suite the config cannot play (UM with a map file, more maps than the set has).
env::EnvConfig suite_env_config(const TrainConfig& config, const EvalOptions& options);
// The PM suite's prior: options.prior, or "paper-misspecified" when it is empty.
std::string suite_prior(const EvalOptions& options);
// The seed of the generator a network's actions are sampled from in an evaluation of `options`
// (evaluate(), measure_policy_headroom(); a NetworkPolicy meant to act as evaluate() does).
std::uint64_t action_seed(const EvalOptions& options);

// Runs a reference policy on the suite: the episodes evaluate() plays (same maps and seeds,
// env::run_reference_episodes), one after the other. oracle-risk plans with the w_k of
// `planning_tables` (file or preset); "" means the suite's: the PM prior in PM, the world's truth
// otherwise. The world always scores under its truth. local-greedy explores from options.seed.
// The report's final_tables are the planning tables (the truth for the other two) and its
// calibration compares them with the truth (max_error_to_truth; nothing calibrates).
EvalResult evaluate_reference(const TrainConfig& config, env::ReferencePolicy policy,
                              const std::string& planning_tables, double lambda,
                              const EvalOptions& options);

// A trained network as an env::ScriptedPolicy, to play it one world at a time through
// env::run_reference_episodes: the episodes (maps and seeds) evaluate() and the reference
// policies play, with an observer that sees every step (trails, hazard entries by cause). The
// network reads `tables` as its safety context, fixed for the whole run (nothing calibrates);
// actions are sampled from its policy with a generator seeded by `seed` (argmax with `greedy`);
// the GRU actor's state starts at zero in every episode. Unlike the scripted policies, act()
// allocates (tensors). The network's tables and mode are restored when the policy is destroyed.
class NetworkPolicy : public env::ScriptedPolicy {
 public:
  NetworkPolicy(ActorCritic& net, const TrainConfig& config, const semantics::Tables& tables,
                std::uint64_t seed, bool greedy = false);
  ~NetworkPolicy() override;
  NetworkPolicy(const NetworkPolicy&) = delete;
  NetworkPolicy& operator=(const NetworkPolicy&) = delete;

  void begin_episode(const env::CoverageWorld& world, std::uint64_t seed) override;
  void act(const env::CoverageWorld& world, std::span<int> actions) override;

 private:
  struct Saved;
  ActorCritic& net_;
  std::unique_ptr<Saved> saved_;
  std::mt19937_64 rng_;
  bool greedy_;
  bool start_ = true;
  std::vector<float> starts_;
  torch::Tensor hidden_;
};

// A trained policy's semantic headroom (fmea/env/headroom.hpp with the network as the player):
// the network plays the suite's episodes (options.suite, num_maps, episodes_per_map, seed; PM
// plays the ID world) twice, once with the world's true tables as its safety context and once
// with `prior`, both fixed (NetworkPolicy: nothing calibrates), both scored under the truth.
// Actions are sampled (argmax with options.greedy) from generators seeded alike in both plays.
// It answers whether the tables a policy is given change what it does: near 0 with an interval
// across 0, they do not, whatever the planner's headroom in that world. Throws
// std::invalid_argument when the prior's causes, modes or effects are not the world's.
env::HeadroomReport measure_policy_headroom(ActorCritic& net, const TrainConfig& config,
                                            const semantics::Tables& prior,
                                            const EvalOptions& options);

MetricSummary summarize(const std::vector<double>& values);

// The report's "options" object (docs/formats.md).
nlohmann::json eval_options_to_json(const EvalOptions& options);

// JSON report of an evaluation (docs/formats.md, "evaluation report").
std::string eval_result_to_json(const EvalResult& result);

}  // namespace fmea::policy
