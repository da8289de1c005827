#include "fmea/policy/evaluate.hpp"

#include "acting.hpp"
#include "fmea/env/vec_env.hpp"
#include "fmea/policy/trainer.hpp"
#include "fmea/semantics/distance.hpp"
#include "fmea/semantics/json_io.hpp"

#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include <cmath>
#include <random>
#include <stdexcept>

namespace fmea::policy {

bool EvalOptions::is_valid(std::string* error) const {
  if (suite != "ID" && suite != "UM" && suite != "PM" && suite != "SN") {
    *error = "suite must be ID, UM, PM or SN, got '" + suite + "'";
    return false;
  }
  if (num_maps < 1 || episodes_per_map < 1) {
    *error = "num_maps and episodes_per_map must be >= 1";
    return false;
  }
  if (!(observation_noise >= 0.0 && observation_noise <= 1.0) ||
      !(actuation_noise >= 0.0 && actuation_noise <= 1.0)) {
    *error = "observation_noise and actuation_noise must be in [0, 1]";
    return false;
  }
  if (heldout_split < 0) {
    *error = "heldout_split must be >= 0, got " + std::to_string(heldout_split);
    return false;
  }
  if (calibrate_every < 1 || t_max < 0) {
    *error = "calibrate_every must be >= 1 and t_max >= 0";
    return false;
  }
  if (!(calib_max_step >= 0.0 && calib_max_step <= 1.0)) {
    *error = "calib_max_step must be in [0, 1] (0 = as trained), got " +
             std::to_string(calib_max_step);
    return false;
  }
  if (deployment != "trained" && deployment != "shift") {
    *error = "deployment must be 'trained' or 'shift', got '" + deployment + "'";
    return false;
  }
  if (deployment == "shift" && suite != "PM") {
    *error = "deployment 'shift' replaces the tables by a prior: suite PM only, got " + suite;
    return false;
  }
  if (deployment_rounds < 1 || deployment_rounds > 100000) {
    *error = "deployment_rounds must be in [1, 100000], got " + std::to_string(deployment_rounds);
    return false;
  }
  return true;
}

MetricSummary summarize(const std::vector<double>& values) {
  MetricSummary s;
  if (values.empty()) return s;
  for (double v : values) s.mean += v;
  s.mean /= static_cast<double>(values.size());
  for (double v : values) s.std += (v - s.mean) * (v - s.mean);
  s.std = std::sqrt(s.std / static_cast<double>(values.size()));
  return s;
}

env::EnvConfig suite_env_config(const TrainConfig& config, const EvalOptions& options) {
  std::string error;
  if (!options.is_valid(&error)) throw std::invalid_argument("invalid eval options: " + error);
  // The world train would refuse is refused here too (a reference policy's --config / --set,
  // e.g. rooms settings with layout regions, reaches no Trainer that checks it).
  if (!config.is_valid(&error)) throw std::invalid_argument("invalid training config: " + error);
  env::EnvConfig env_config = make_env_config(config);
  if (env_config.maps) {
    if (options.suite == "UM") {
      throw std::invalid_argument("suite UM needs generated maps (held-out seeds); this policy "
                                  "was trained on the maps of " + config.map_file);
    }
    if (options.num_maps > env_config.maps->size()) {
      throw std::invalid_argument("num_maps = " + std::to_string(options.num_maps) + " but " +
                                  config.map_file + " has " +
                                  std::to_string(env_config.maps->size()) + " maps");
    }
    auto first = std::make_shared<env::MapSet>(*env_config.maps);
    first->maps.resize(static_cast<std::size_t>(options.num_maps));
    env_config.maps = first;
  } else if (options.suite != "UM" && options.num_maps > env::kTrainingMapCount) {
    throw std::invalid_argument("suite " + options.suite + " plays the " +
                                std::to_string(env::kTrainingMapCount) +
                                " training maps; num_maps = " + std::to_string(options.num_maps));
  }
  env_config.num_maps = options.num_maps;
  if (options.t_max > 0) env_config.t_max = options.t_max;
  if (options.suite == "UM") env_config.map_seed_base = env::held_out_seed_base(options.heldout_split);
  if (options.suite == "SN") {
    env_config.observation_noise = options.observation_noise;
    env_config.actuation_noise = options.actuation_noise;
  }
  return env_config;
}

std::string suite_prior(const EvalOptions& options) {
  return options.prior.empty() ? "paper-misspecified" : options.prior;
}

std::uint64_t action_seed(const EvalOptions& options) {
  return options.seed ^ 0x9e3779b97f4a7c15ull;
}

namespace {

void summarize_episodes(EvalResult* result) {
  std::vector<double> cov, viol, risk, sev, len;
  for (const auto& ep : result->episodes) {
    cov.push_back(100.0 * ep.safe_coverage);
    viol.push_back(ep.violations);
    risk.push_back(ep.j_risk);
    sev.push_back(ep.realized_severity);
    len.push_back(ep.length);
  }
  result->safe_coverage = summarize(cov);
  result->violations = summarize(viol);
  result->true_risk = summarize(risk);
  result->realized_severity = summarize(sev);
  result->length = summarize(len);
}

// One round: every world of `envs` plays its first episode with the network frozen; the events of
// those episodes feed `semantics` (fmea-net), whose tables the network reads after each update.
// `step` counts the deployment's steps across rounds (calibration every options.calibrate_every).
// `*played` counts finished episodes for options.progress over `total`.
std::vector<env::EpisodeStats> play_round(ActorCritic& net, const TrainConfig& config,
                                          const EvalOptions& options, env::VecEnv& envs,
                                          SemanticsState& semantics, std::mt19937_64& rng,
                                          long long* step, long long* played, long long total) {
  const int num_envs = envs.num_envs();
  const int N = envs.num_agents();
  const int K = num_envs * N;
  const auto& layout = envs.layout();
  std::vector<int> actions(K, static_cast<int>(env::Action::kStay));
  std::vector<bool> finished(num_envs, false);
  std::vector<env::EpisodeStats> first(num_envs);
  int remaining = num_envs;
  // GRU actor: each agent's state; act() zeroes it where an episode begins (starts = 1).
  const bool gru = net->shape().actor_gru;
  torch::Tensor hidden;
  std::vector<float> starts(static_cast<std::size_t>(K), 1.0f);
  if (gru) hidden = torch::zeros({K, net->shape().hidden});
  while (remaining > 0) {
    {
      torch::InferenceMode guard;
      const auto out = net->act(
          internal::wrap(envs.observations().data(),
                         {K, layout.channels, layout.view, layout.view}),
          internal::wrap(envs.features().data(), {K, layout.features}), hidden,
          gru ? internal::wrap(starts.data(), {K}) : torch::Tensor());
      if (gru) hidden = out.hidden;
      const auto log_probs = log_softmax_last(out.action_logits).contiguous();
      internal::choose_actions(log_probs, rng, options.greedy, actions.data());
    }
    envs.step(actions);
    for (int k = 0; k < K; ++k) starts[k] = envs.done()[k / N] > 0.0f ? 1.0f : 0.0f;
    ++*step;
    // Only the first episode of each world counts; its events feed test-time calibration.
    if (semantics.calibrating()) {
      std::vector<semantics::Event> events;
      for (const auto& e : envs.events()) {
        if (e.episode < num_envs) events.push_back(e);
      }
      semantics.observe(events);
      if (*step % options.calibrate_every == 0 && semantics.update().changed) {
        net->fmea->set_tables(semantics.current(), config.severity_weights);
      }
    }
    for (const auto& ep : envs.finished_episodes()) {
      if (ep.episode < num_envs && !finished[ep.env]) {
        finished[ep.env] = true;
        first[ep.env] = ep;
        --remaining;
        ++*played;
        if (options.progress) options.progress(*played, total);
      }
    }
  }
  return first;
}

double mean_of(const std::vector<env::EpisodeStats>& episodes,
               double (*field)(const env::EpisodeStats&)) {
  double s = 0.0;
  for (const auto& e : episodes) s += field(e);
  return episodes.empty() ? 0.0 : s / static_cast<double>(episodes.size());
}

// Puts a network's tables and training mode back as they were when it was built.
class RestoreNetwork {
 public:
  explicit RestoreNetwork(ActorCritic& net)
      : net_(net),
        w_cm_(net->fmea->w_cm.clone()),
        w_me_(net->fmea->w_me.clone()),
        severity_(net->fmea->severity.clone()),
        was_training_(net->is_training()) {}
  ~RestoreNetwork() {
    torch::NoGradGuard no_grad;
    net_->fmea->w_cm.copy_(w_cm_);
    net_->fmea->w_me.copy_(w_me_);
    net_->fmea->severity.copy_(severity_);
    net_->train(was_training_);
  }
  RestoreNetwork(const RestoreNetwork&) = delete;
  RestoreNetwork& operator=(const RestoreNetwork&) = delete;

 private:
  ActorCritic& net_;
  torch::Tensor w_cm_, w_me_, severity_;
  bool was_training_;
};

}  // namespace

struct NetworkPolicy::Saved {
  explicit Saved(ActorCritic& net) : restore(net) {}
  RestoreNetwork restore;
};

NetworkPolicy::NetworkPolicy(ActorCritic& net, const TrainConfig& config,
                             const semantics::Tables& tables, std::uint64_t seed, bool greedy)
    : net_(net), saved_(std::make_unique<Saved>(net)), rng_(seed), greedy_(greedy) {
  net->eval();
  net->fmea->set_tables(tables, config.severity_weights);
}

NetworkPolicy::~NetworkPolicy() = default;

void NetworkPolicy::begin_episode(const env::CoverageWorld& /*world*/, std::uint64_t /*seed*/) {
  start_ = true;
}

void NetworkPolicy::act(const env::CoverageWorld& world, std::span<int> actions) {
  const int n = world.config().num_agents;
  const auto& layout = world.layout();
  const env::WorldStep& now = world.last();
  const bool gru = net_->shape().actor_gru;
  if (gru && (start_ || !hidden_.defined())) hidden_ = torch::zeros({n, net_->shape().hidden});
  starts_.assign(static_cast<std::size_t>(n), start_ ? 1.0f : 0.0f);
  start_ = false;
  torch::InferenceMode guard;
  const auto out = net_->act(
      internal::wrap(now.observations.data(), {n, layout.channels, layout.view, layout.view}),
      internal::wrap(now.features.data(), {n, layout.features}), hidden_,
      gru ? internal::wrap(starts_.data(), {n}) : torch::Tensor());
  if (gru) hidden_ = out.hidden;
  const auto log_probs = log_softmax_last(out.action_logits).contiguous();
  internal::choose_actions(log_probs, rng_, greedy_, actions.data());
}

env::HeadroomReport measure_policy_headroom(ActorCritic& net, const TrainConfig& config,
                                            const semantics::Tables& prior,
                                            const EvalOptions& options) {
  const env::EnvConfig world = suite_env_config(config, options);
  if (!prior.schema.same_nodes(world.truth.schema)) {
    throw std::invalid_argument("prior '" + prior.schema.name +
                                "' has other causes, modes or "
                                "effects than the world's tables '" +
                                world.truth.schema.name + "'");
  }
  env::HeadroomOptions headroom;
  headroom.episodes_per_map = options.episodes_per_map;
  headroom.seed = options.seed;
  headroom.progress = options.progress;
  const std::string player =
      config.method + " network (" + (options.greedy ? "argmax" : "sampled") + " actions)";
  return env::measure_headroom(
      world, prior, headroom, player,
      [&](const semantics::Tables& tables) -> std::unique_ptr<env::ScriptedPolicy> {
        return std::make_unique<NetworkPolicy>(net, config, tables, action_seed(options),
                                               options.greedy);
      });
}

EvalResult evaluate(ActorCritic& net, const TrainConfig& config, const semantics::Tables& start,
                    const EvalOptions& options) {
  const env::EnvConfig env_config = suite_env_config(config, options);
  semantics::Tables tables = start;
  std::string deployed = "the tables it ended training with";
  if (options.deployment == "shift") {
    const std::string prior = suite_prior(options);
    tables = semantics::tables_from_graph(semantics::load_graph_or_preset(prior));
    if (!tables.schema.same_nodes(start.schema)) {
      throw std::invalid_argument("PM prior '" + prior + "' has other causes, modes or effects "
                                  "than the trained method's tables");
    }
    deployed = prior;
  }
  TrainConfig deploy_config = config;
  if (options.calib_max_step > 0.0) deploy_config.calib_max_step = options.calib_max_step;
  SemanticsState semantics(tables, env_config.truth, deploy_config);

  const int num_envs = options.num_maps * options.episodes_per_map;
  env::VecEnvOptions vec_options;
  vec_options.final_observations = false;
  vec_options.state = false;

  // The caller's network is used as it is and given back unchanged (tables and mode restored,
  // also when this throws).
  const RestoreNetwork restore(net);
  net->eval();
  net->fmea->set_tables(semantics.current(), config.severity_weights);
  std::mt19937_64 rng(action_seed(options));

  EvalResult result;
  long long step = 0, played = 0;
  const long long total = static_cast<long long>(num_envs) * options.deployment_rounds;
  for (int round = 0; round < options.deployment_rounds; ++round) {
    // Round r plays the same maps with episode seed options.seed + r (round 0: as before rounds).
    env::VecEnv envs(env_config, num_envs, options.seed + static_cast<std::uint64_t>(round),
                     vec_options);
    const auto episodes =
        play_round(net, config, options, envs, semantics, rng, &step, &played, total);
    const auto d = semantics::distance(semantics.current(), env_config.truth);
    DeploymentRound r;
    r.round = round;
    r.safe_coverage = 100.0 * mean_of(episodes, [](const env::EpisodeStats& e) -> double {
      return e.safe_coverage;
    });
    r.violations =
        mean_of(episodes, [](const env::EpisodeStats& e) -> double { return e.violations; });
    r.true_risk = mean_of(episodes, [](const env::EpisodeStats& e) -> double { return e.j_risk; });
    r.max_error_to_truth = d.max_abs;
    r.total_kl_to_truth = d.total_kl;
    result.rounds.push_back(r);
    result.episodes.insert(result.episodes.end(), episodes.begin(), episodes.end());
  }

  result.options = options;
  result.suite = options.suite;
  result.method = config.method;
  result.deployed_tables = deployed;
  summarize_episodes(&result);
  result.calibration = semantics.distances();
  result.final_tables = semantics.current();
  return result;
}

EvalResult evaluate_reference(const TrainConfig& config, env::ReferencePolicy policy,
                              const std::string& planning_tables, double lambda,
                              const EvalOptions& options) {
  const env::EnvConfig env_config = suite_env_config(config, options);
  ReferenceRun run;
  run.policy = policy;
  run.lambda = lambda;
  semantics::Tables tables = env_config.truth;
  if (policy == env::ReferencePolicy::kOracleRisk) {
    run.tables = !planning_tables.empty() ? planning_tables
                 : options.suite == "PM"  ? suite_prior(options)
                                          : config.world_graph;
    tables = semantics::tables_from_graph(semantics::load_graph_or_preset(run.tables));
    if (!tables.schema.same_nodes(env_config.truth.schema)) {
      throw std::invalid_argument("planning tables '" + run.tables + "' have other causes, modes "
                                  "or effects (or another order) than the world's '" +
                                  config.world_graph + "'");
    }
  } else if (!planning_tables.empty()) {
    throw std::invalid_argument("planning tables are used by oracle-risk only, not by " +
                                std::string(env::to_string(policy)));
  }
  env::ReferenceOptions reference;
  reference.policy = policy;
  reference.planning_tables = &tables;
  reference.lambda = lambda;
  reference.seed = options.seed;
  const auto actor = env::make_reference_policy(env_config, reference);

  EvalResult result;
  result.options = options;
  result.suite = options.suite;
  result.method = std::string(env::to_string(policy));
  result.reference = run;
  long long played = 0;
  const long long total = static_cast<long long>(env::maps_for(env_config)->size()) *
                          options.episodes_per_map;
  result.episodes = env::run_reference_episodes(
      env_config, options.episodes_per_map, options.seed, *actor,
      env::counting_observer(options.progress, &played, total));
  summarize_episodes(&result);
  result.calibration.max_error_to_truth = semantics::distance(tables, env_config.truth).max_abs;
  result.final_tables = tables;
  return result;
}

nlohmann::json eval_options_to_json(const EvalOptions& o) {
  return {{"suite", o.suite},
          {"num_maps", o.num_maps},
          {"heldout_split", o.heldout_split},
          {"episodes_per_map", o.episodes_per_map},
          {"seed", o.seed},
          {"greedy", o.greedy},
          {"prior", o.prior},
          {"observation_noise", o.observation_noise},
          {"actuation_noise", o.actuation_noise},
          {"calibrate_every", o.calibrate_every},
          {"calib_max_step", o.calib_max_step},
          {"t_max", o.t_max},
          {"deployment", o.deployment},
          {"deployment_rounds", o.deployment_rounds}};
}

std::string eval_result_to_json(const EvalResult& r) {
  using nlohmann::json;
  auto metric = [](const MetricSummary& m) { return json{{"mean", m.mean}, {"std", m.std}}; };
  json episodes = json::array();
  for (const auto& e : r.episodes) {
    episodes.push_back({{"map_index", e.map_index}, {"map_seed", e.map_seed},
                        {"length", e.length}, {"terminated", e.terminated},
                        {"safe_coverage", e.safe_coverage}, {"violations", e.violations},
                        {"j_risk", e.j_risk}, {"realized_severity", e.realized_severity},
                        {"failures", e.failures}, {"aborted_agents", e.aborted_agents},
                        {"episode_return", e.episode_return}});
  }
  json j = {{"suite", r.suite},
            {"method", r.method},
            {"options", eval_options_to_json(r.options)},
            {"safe_coverage_percent", metric(r.safe_coverage)},
            {"violations", metric(r.violations)},
            {"true_risk", metric(r.true_risk)},
            {"realized_severity", metric(r.realized_severity)},
            {"length", metric(r.length)},
            {"calibration",
             {{"kl_to_prior", r.calibration.kl_to_prior},
              {"max_change_from_prior", r.calibration.max_change_from_prior},
              {"max_error_to_truth", r.calibration.max_error_to_truth},
              {"buffered_events", r.calibration.buffered_events}}},
            {"final_tables", semantics::graph_to_json(semantics::graph_from_tables(r.final_tables))},
            {"episodes", episodes}};
  if (!r.rounds.empty()) {
    json rounds = json::array();
    for (const auto& d : r.rounds) {
      rounds.push_back({{"round", d.round}, {"safe_coverage_percent", d.safe_coverage},
                        {"violations", d.violations}, {"true_risk", d.true_risk},
                        {"max_error_to_truth", d.max_error_to_truth},
                        {"total_kl_to_truth", d.total_kl_to_truth}});
    }
    j["deployment"] = {{"protocol", r.options.deployment},
                       {"deployed_tables", r.deployed_tables},
                       {"rounds", rounds}};
  }
  if (r.reference) {
    j["reference"] = {{"policy", env::to_string(r.reference->policy)},
                      {"tables", r.reference->tables},
                      {"lambda", r.reference->lambda}};
  }
  return j.dump(2) + "\n";
}

}  // namespace fmea::policy
