#include "fmea/policy/trainer.hpp"

#include "fmea/semantics/json_io.hpp"
#include "acting.hpp"
#include "data_parallel.hpp"

#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <numeric>
#include <optional>
#include <tuple>
#include <sstream>

namespace fmea::policy {
namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

using internal::wrap;

std::string human_duration(double s) {
  if (!std::isfinite(s) || s < 0) return "?";
  const auto total = static_cast<long>(s + 0.5);
  std::ostringstream o;
  if (total >= 3600) o << total / 3600 << "h";
  if (total >= 60) o << (total % 3600) / 60 << "m";
  o << total % 60 << "s";
  return o.str();
}

}  // namespace

// Storage of one iteration's rollout, [T, B*N] per quantity (the view [T, B*N, C, V, V]).
struct Trainer::Rollout {
  int T = 0, K = 0;  // steps, agent streams (B * N)
  std::vector<float> view, features, log_prob, value, cost_value, reward, task_reward, cost,
      nonterminal, alive, risk, norm_value, norm_cost_value;
  std::vector<float> all_log_probs;  // [T, K, A]: the behaviour policy, for MACPO's KL
  std::vector<std::int64_t> action, labels;
  std::vector<float> advantages, returns, cost_advantages, cost_returns;
  // GRU actor: [T, K, H] the state the previous step left (act() zeroes it where the episode
  // begins) and [T, K] 1 where step t began an episode.
  std::vector<float> actor_hidden, starts;
  internal::RolloutEvents events;  // data parallel only

  void allocate(int steps, int streams, int obs_size, int feature_size, int gru_hidden) {
    T = steps;
    K = streams;
    const auto tk = static_cast<std::size_t>(T) * K;
    actor_hidden.assign(tk * gru_hidden, 0.0f);
    starts.assign(gru_hidden > 0 ? tk : 0, 0.0f);
    view.assign(tk * obs_size, 0.0f);
    features.assign(tk * feature_size, 0.0f);
    for (auto* v : {&log_prob, &reward, &task_reward, &cost, &nonterminal, &alive, &risk,
                    &advantages, &returns, &cost_advantages, &cost_returns, &norm_value,
                    &norm_cost_value}) {
      v->assign(tk, 0.0f);
    }
    value.assign(tk + K, 0.0f);
    cost_value.assign(tk + K, 0.0f);
    action.assign(tk, 0);
    all_log_probs.assign(tk * env::kNumActions, 0.0f);
    labels.assign(tk * env::kNumActions, 0);
  }
};

const std::vector<std::string>& iteration_log_columns() {
  static const std::vector<std::string> columns = {
      "iteration", "global_step", "agent_steps", "charts/episodes", "charts/episodic_return",
      "charts/safe_coverage", "charts/violations", "charts/true_risk", "charts/module_risk",
      "charts/episode_cost", "losses/policy", "losses/value", "losses/entropy", "losses/cause",
      "charts/cause_accuracy", "losses/approx_kl", "losses/clip_fraction", "losses/cost_value",
      "charts/lagrange_multiplier", "losses/trust_region_accepted", "charts/episode_length",
      "calibration/kl_to_prior", "calibration/max_change",
      "calibration/truth_max_error", "calibration/events", "time/env", "time/inference",
      "time/update", "time/calibration", "time/comm", "charts/agent_steps_per_second"};
  return columns;
}

std::vector<double> iteration_log_values(const IterationLog& l) {
  return {static_cast<double>(l.iteration), static_cast<double>(l.env_steps),
          static_cast<double>(l.agent_steps), static_cast<double>(l.episodes), l.episodic_return,
          l.safe_coverage, l.violations, l.true_risk, l.module_risk, l.episode_cost,
          l.policy_loss, l.value_loss, l.entropy, l.cause_loss, l.cause_accuracy, l.approx_kl,
          l.clip_fraction, l.cost_value_loss, l.lagrange_multiplier, l.trust_region_accepted,
          l.episode_length, l.calibration_kl,
          l.calibration_max_change, l.calibration_truth_max_error,
          static_cast<double>(l.calibration_events), l.time_env, l.time_inference, l.time_update,
          l.time_calibration, l.time_comm, l.agent_steps_per_second};
}

env::EnvConfig make_env_config(const TrainConfig& c) {
  env::EnvConfig e;
  e.width = c.width;
  e.height = c.height;
  e.num_agents = c.num_agents;
  e.t_max = c.t_max;
  e.coverage_threshold = c.coverage_threshold;
  e.density = env::parse_density(c.density);
  e.truth = semantics::tables_from_graph(semantics::load_graph_or_preset(c.world_graph));
  e.observation_noise = c.observation_noise;
  e.actuation_noise = c.actuation_noise;
  e.r_obs = c.r_obs;
  e.r_com = c.r_com;
  if (!c.map_file.empty()) {
    e.maps = std::make_shared<const env::MapSet>(env::load_map_set(c.map_file));
  }
  if (!c.effect_kinds.empty()) {
    e.effect_kinds = e.resolved_effect_kinds();
    for (const auto& [id, kind] : parse_effect_kinds(c.effect_kinds)) {
      const auto index = e.truth.schema.effect_index(id);
      if (!index) {
        std::string known;
        for (const auto& k : e.truth.schema.effect_ids) known += (known.empty() ? "" : ", ") + k;
        throw std::invalid_argument("effect_kinds: '" + id + "' is not an effect of world_graph '" +
                                    c.world_graph + "' (its effects: " + known + ")");
      }
      e.effect_kinds[static_cast<std::size_t>(*index)] = env::parse_effect_kind(kind);
    }
  }
  return e;
}

Trainer::Trainer(TrainConfig config, std::shared_ptr<Communicator> comm)
    : config_(std::move(config)),
      comm_(comm ? std::move(comm) : local_communicator()),
      rng_(config_.seed) {
  std::string error;
  if (!config_.is_valid(&error)) throw std::invalid_argument("invalid training config: " + error);
  if (comm_->size() > 1) internal::check_same_config(*comm_, config_to_json(config_));
  if (comm_->size() > 1 && config_.method == "macpo") {
    throw std::invalid_argument("method macpo runs in one process only (its trust-region step is "
                                "not data parallel); got world size " +
                                std::to_string(comm_->size()));
  }
  torch::set_num_threads(config_.threads);
  torch::manual_seed(config_.seed);
  env_config_ = make_env_config(config_);
  env::VecEnvOptions env_options;
  env_options.shard = comm_->rank();
  env_options.num_shards = comm_->size();
  envs_ = std::make_unique<env::VecEnv>(env_config_, config_.num_envs, config_.seed * 7919 + 17,
                                        env_options);

  const semantics::Tables prior =
      semantics::tables_from_graph(semantics::load_graph_or_preset(config_.prior_graph));
  if (!prior.schema.same_nodes(env_config_.truth.schema)) {
    throw std::invalid_argument("prior_graph '" + config_.prior_graph +
                                "' has other causes, modes or effects (or another order) than "
                                "world_graph '" + config_.world_graph +
                                "': the world's hazard classes and diagnostics use the truth's");
  }
  semantics_ = SemanticsState(prior, env_config_.truth, config_);

  const auto& layout = envs_->layout();
  shape_.view_channels = layout.channels;
  shape_.view_size = layout.view;
  shape_.agent_features = layout.features;
  shape_.num_causes = prior.num_causes();
  shape_.num_modes = prior.num_modes();
  shape_.num_effects = prior.num_effects();
  shape_.num_targets = config_.per_target_belief ? env::kNumActions : 1;
  shape_.hidden = config_.hidden;
  shape_.use_context = config_.use_context;
  shape_.use_tables = config_.use_tables;
  shape_.context_grad = config_.context_grad;
  shape_.cost_critic = config_.method == "macpo" || config_.method == "mappo-lagrangian";
  shape_.actor_gru = config_.actor_gru;
  if (config_.method == "macpo") {
    shape_.actor_heads = config_.num_agents;
    shape_.detach_actor_input = true;
  }
  net_ = ActorCritic(shape_);
  net_->fmea->set_tables(semantics_.current(), config_.severity_weights);
  // Every rank starts from rank 0's network (equal already, from the same seed; this makes it so).
  comm_->broadcast(net_->parameters());

  std::vector<torch::Tensor> actor_params, critic_params;
  const bool trust_region = config_.method == "macpo";
  for (const auto& p : net_->named_parameters()) {
    const bool critic = p.key().rfind("critic", 0) == 0 || p.key().rfind("cost_critic", 0) == 0;
    // MACPO's actor heads move only by the trust-region step.
    if (trust_region && p.key().rfind("actor", 0) == 0) continue;
    (critic ? critic_params : actor_params).push_back(p.value());
  }
  optimizer_ = std::make_unique<FlatAdam>(
      std::vector<FlatAdam::Group>{{actor_params, config_.actor_lr},
                                   {critic_params, config_.critic_lr}});
  lagrange_ = config_.lagrange_init;
  rollout_ = std::make_unique<Rollout>();
  rollout_->allocate(config_.rollout_steps, config_.num_envs * config_.num_agents,
                     layout.observation_size(), layout.features,
                     config_.actor_gru ? config_.hidden : 0);
  if (config_.actor_gru) {
    actor_state_ = torch::zeros({rollout_->K, config_.hidden});
    episode_start_.assign(static_cast<std::size_t>(rollout_->K), 1.0f);
  }
}

Trainer::~Trainer() = default;

void Trainer::collect(IterationLog* log) {
  Rollout& r = *rollout_;
  const int N = config_.num_agents;
  const int K = r.K;
  const auto& layout = envs_->layout();
  const int obs = layout.observation_size();
  const int F = layout.features;
  const int targets = shape_.num_targets;
  const bool per_target = targets > 1;
  const bool cost_critic = shape_.cost_critic;
  std::vector<int> actions(K);
  double module_risk_sum = 0.0, live = 0.0;
  double ret = 0.0, cov = 0.0, viol = 0.0, risk = 0.0, length = 0.0;
  int episodes = 0;
  double t_env = 0.0, t_inf = 0.0;

  const bool gru = config_.actor_gru;
  const int H = config_.hidden;
  // `hidden`, `starts`: the GRU actor's state and episode starts, as act() takes them
  // (undefined: feedforward actor, or only the values are wanted).
  auto evaluate_values = [&](const float* view, const float* feats, const float* alive,
                             float* value_out, float* cost_out, PolicyOutput* out,
                             const torch::Tensor& hidden = {}, const torch::Tensor& starts = {}) {
    torch::InferenceMode guard;
    auto o = net_->act(wrap(view, {K, layout.channels, layout.view, layout.view}),
                       wrap(feats, {K, F}), hidden, starts);
    auto alive_t = wrap(alive, {K});
    auto v = net_->value(o.features, alive_t, N).contiguous();
    std::memcpy(value_out, v.data_ptr<float>(), sizeof(float) * K);
    if (cost_out) {
      auto c = net_->value(o.features, alive_t, N, true).contiguous();
      std::memcpy(cost_out, c.data_ptr<float>(), sizeof(float) * K);
    }
    if (out) *out = std::move(o);
  };

  for (int t = 0; t < r.T; ++t) {
    const auto off = static_cast<std::size_t>(t) * K;
    auto start = Clock::now();
    std::memcpy(&r.view[off * obs], envs_->observations().data(), sizeof(float) * K * obs);
    std::memcpy(&r.features[off * F], envs_->features().data(), sizeof(float) * K * F);
    std::memcpy(&r.alive[off], envs_->alive().data(), sizeof(float) * K);
    std::memcpy(&r.labels[off * env::kNumActions], envs_->next_cell_classes().data(),
                sizeof(std::int64_t) * K * env::kNumActions);

    torch::Tensor hidden, starts;
    if (gru) {
      // The last step's state and who begins an episode now, kept for the update's chunks.
      std::memcpy(&r.starts[off], episode_start_.data(), sizeof(float) * K);
      std::memcpy(&r.actor_hidden[off * H], actor_state_.contiguous().data_ptr<float>(),
                  sizeof(float) * K * H);
      hidden = wrap(&r.actor_hidden[off * H], {K, H});
      starts = wrap(&r.starts[off], {K});
    }
    PolicyOutput out;
    evaluate_values(&r.view[off * obs], &r.features[off * F], &r.alive[off],
                    &r.norm_value[off], cost_critic ? &r.norm_cost_value[off] : nullptr, &out,
                    hidden, starts);
    if (gru) actor_state_ = out.hidden;
    const auto log_probs = log_softmax_last(out.action_logits).contiguous();
    const auto risk_t = out.risk.contiguous();
    const float* lp = log_probs.data_ptr<float>();
    const float* rk = risk_t.data_ptr<float>();
    // One generator word per agent: draw every rank's and use this rank's, so the generator
    // stays in lockstep and rank r's agents get the draws one process would give them.
    rng_.discard(static_cast<unsigned long long>(comm_->rank()) * K);
    internal::choose_actions(log_probs, rng_, false, actions.data());
    rng_.discard(static_cast<unsigned long long>(comm_->size() - 1 - comm_->rank()) * K);
    std::memcpy(&r.all_log_probs[off * env::kNumActions], lp,
                sizeof(float) * K * env::kNumActions);
    for (int k = 0; k < K; ++k) {
      const int a = actions[k];
      r.action[off + k] = a;
      r.log_prob[off + k] = lp[k * env::kNumActions + a];
      r.risk[off + k] = per_target ? rk[k * targets + a] : rk[k * targets];
      if (r.alive[off + k] > 0.0f) {
        module_risk_sum += r.risk[off + k];
        live += 1.0;
      }
    }
    t_inf += seconds_since(start);

    start = Clock::now();
    envs_->step(actions);
    t_env += seconds_since(start);

    const auto rewards = envs_->rewards();
    const auto costs = envs_->costs();
    const auto violations = envs_->violations();
    const auto done = envs_->done();
    const auto truncated = envs_->truncated();
    const auto alive_next = envs_->alive();
    for (int k = 0; k < K; ++k) {
      const int b = k / N;
      if (gru) episode_start_[k] = done[b] > 0.0f ? 1.0f : 0.0f;
      const float task = rewards[k];
      float shaped = task - static_cast<float>(config_.beta) * r.risk[off + k] -
                     static_cast<float>(config_.penalty_beta) * violations[k];
      r.task_reward[off + k] = task;
      r.cost[off + k] = costs[k];
      const bool ended = done[b] > 0.0f || (r.alive[off + k] > 0.0f && alive_next[k] == 0.0f);
      r.nonterminal[off + k] = ended ? 0.0f : 1.0f;
      r.reward[off + k] = shaped;
    }
    // Truncated episodes: bootstrap from the value of their last observation.
    bool any_truncated = false;
    for (int b = 0; b < config_.num_envs; ++b) any_truncated = any_truncated || truncated[b] > 0;
    if (any_truncated) {
      start = Clock::now();
      // After the auto-reset alive() belongs to the next episode; who was still active at the end
      // of the truncated one is in its final state (per agent: x, y, alive, ...).
      const auto final_state = envs_->final_state_features();
      const int state_size = envs_->layout().state_features;
      std::vector<float> final_alive(K), v(K), c(K);
      for (int k = 0; k < K; ++k) {
        final_alive[k] = final_state[(k / N) * state_size + 2 + 6 * (k % N) + 2];
      }
      evaluate_values(envs_->final_observations().data(), envs_->final_features().data(),
                      final_alive.data(), v.data(), cost_critic ? c.data() : nullptr, nullptr);
      for (int k = 0; k < K; ++k) {
        const int b = k / N;
        // An agent that aborted on this step ended its stream: no bootstrap.
        if (truncated[b] > 0.0f && final_alive[k] > 0.0f) {
          const float gamma = static_cast<float>(config_.gamma);
          r.reward[off + k] += gamma * to_value(value_norm_, v[k]);
          if (cost_critic) {
            r.cost[off + k] += static_cast<float>(config_.cost_gamma) *
                               to_value(cost_norm_, c[k]);
          }
        }
      }
      t_inf += seconds_since(start);
    }

    start = Clock::now();
    if (comm_->size() == 1) {
      semantics_.observe(envs_->events());
    } else if (semantics_.calibrating()) {
      r.events.add_step(envs_->events());
    }
    log->time_calibration += seconds_since(start);
    for (const auto& ep : envs_->finished_episodes()) {
      ++episodes;
      ret += ep.episode_return;
      cov += ep.safe_coverage;
      viol += ep.violations;
      risk += ep.j_risk;
      length += ep.length;
    }
  }
  // Bootstrap values after the last step.
  {
    auto start = Clock::now();
    const auto off = static_cast<std::size_t>(r.T) * K;
    std::vector<float> v(K), c(K);
    evaluate_values(envs_->observations().data(), envs_->features().data(),
                    envs_->alive().data(), v.data(), cost_critic ? c.data() : nullptr, nullptr);
    for (int k = 0; k < K; ++k) {
      r.value[off + k] = to_value(value_norm_, v[k]);
      r.cost_value[off + k] = to_value(cost_norm_, c[k]);
    }
    t_inf += seconds_since(start);
  }
  const auto tk = static_cast<std::size_t>(r.T) * K;
  for (std::size_t i = 0; i < tk; ++i) {
    r.value[i] = to_value(value_norm_, r.norm_value[i]);
    r.cost_value[i] = to_value(cost_norm_, r.norm_cost_value[i]);
  }
  if (comm_->size() > 1) {
    std::vector<double> sums = {static_cast<double>(episodes), ret, cov, viol, risk, length,
                                module_risk_sum, live};
    comm_->allreduce_sum(&sums);
    episodes = static_cast<int>(sums[0]);
    ret = sums[1], cov = sums[2], viol = sums[3], risk = sums[4], length = sums[5];
    module_risk_sum = sums[6], live = sums[7];
  }
  log->episodes = episodes;
  if (episodes > 0) {
    log->episodic_return = ret / episodes;
    log->safe_coverage = cov / episodes;
    log->violations = viol / episodes;
    log->true_risk = risk / episodes;
    log->episode_cost = risk / episodes;
    log->episode_length = length / episodes;
  }
  log->module_risk = live > 0 ? module_risk_sum / live : 0.0;
  log->time_env = t_env;
  log->time_inference = t_inf;
  agent_steps_ += static_cast<std::int64_t>(r.T) * K * comm_->size();
}

void Trainer::observe_gathered_events() {
  Rollout& r = *rollout_;
  if (comm_->size() == 1 || !semantics_.calibrating()) return;
  semantics_.observe(internal::gather_events(*comm_, r.events));
  r.events.clear();
}

void Trainer::update(IterationLog* log) {
  Rollout& r = *rollout_;
  const int N = config_.num_agents;
  const int K = r.K;
  const int T = r.T;
  const int B = config_.num_envs;
  const auto& layout = envs_->layout();
  const int obs = layout.observation_size();
  const int F = layout.features;
  const bool cost_critic = shape_.cost_critic;

  compute_gae(r.reward.data(), r.value.data(), r.nonterminal.data(), T, K,
              static_cast<float>(config_.gamma), static_cast<float>(config_.gae_lambda),
              r.advantages.data(), r.returns.data());
  if (cost_critic) {
    compute_gae(r.cost.data(), r.cost_value.data(), r.nonterminal.data(), T, K,
                static_cast<float>(config_.cost_gamma), static_cast<float>(config_.gae_lambda),
                r.cost_advantages.data(), r.cost_returns.data());
  }
  const auto tk = static_cast<std::int64_t>(T) * K;
  if (config_.value_normalization && comm_->size() == 1) {
    value_norm_.update(r.returns.data(), r.alive.data(), tk);
    if (cost_critic) cost_norm_.update(r.cost_returns.data(), r.alive.data(), tk);
  } else if (config_.value_normalization) {
    internal::update_normalizer_global(*comm_, &value_norm_, r.returns.data(), r.alive.data(), tk);
    if (cost_critic) {
      internal::update_normalizer_global(*comm_, &cost_norm_, r.cost_returns.data(),
                                         r.alive.data(), tk);
    }
  }
  std::vector<float> target(tk), cost_target(tk);
  for (std::int64_t i = 0; i < tk; ++i) {
    target[i] = to_target(value_norm_, r.returns[i]);
    cost_target[i] = to_target(cost_norm_, r.cost_returns[i]);
  }

  // Rows grouped by world step: (t * B + b) holds the N agents of world b at step t.
  const int S = T * B;
  // The views once in the encoder's channels-last layout ([row, y, x, channel]) rather than a
  // transposing copy per minibatch in every epoch.
  const int C = layout.channels, V = layout.view;
  const auto view_all = wrap(r.view.data(), {S * N, C, V, V})
                            .permute({0, 2, 3, 1})
                            .contiguous()
                            .view({S, N * obs});
  const auto feat_all = wrap(r.features.data(), {S, N * F});
  const auto act_all = wrap(r.action.data(), {S, N});
  const auto lp_all = wrap(r.log_prob.data(), {S, N});
  auto adv_all = wrap(r.advantages.data(), {S, N});
  const auto cadv_all = wrap(r.cost_advantages.data(), {S, N});
  const auto ret_all = wrap(target.data(), {S, N});
  const auto cret_all = wrap(cost_target.data(), {S, N});
  const auto val_all = wrap(r.norm_value.data(), {S, N});
  const auto cval_all = wrap(r.norm_cost_value.data(), {S, N});
  const auto alive_all = wrap(r.alive.data(), {S, N});
  const auto label_all = wrap(r.labels.data(), {S, N * env::kNumActions});

  // Advantage: reward advantage, minus lambda * cost advantage for MAPPO-Lagrangian.
  auto advantage = adv_all.clone();
  if (config_.method == "mappo-lagrangian") advantage = advantage - lagrange_ * cadv_all;
  if (config_.normalize_advantages) {
    const auto flat = advantage.view({-1});
    const auto mask = alive_all.reshape({-1});
    advantage = (comm_->size() == 1 ? normalize_masked(flat, mask)
                                    : internal::normalize_masked_global(*comm_, flat, mask))
                    .view({S, N});
  }

  const bool macpo = config_.method == "macpo";
  if (macpo) {
    auto cost_adv = cadv_all - masked_mean(cadv_all.reshape({-1}), alive_all.reshape({-1}));
    update_macpo_actors(log, advantage, cost_adv);
  }

  // `minibatch` is global: each of the W ranks takes its share of the world steps.
  const int W = comm_->size();
  const int steps_per_batch = std::max(1, config_.minibatch / N / W);
  double pl = 0, vl = 0, ent = 0, cl = 0, acc = 0, kl = 0, cf = 0, cvl = 0;
  int batches = 0;
  const int targets = shape_.num_targets;
  const bool gru = config_.actor_gru;
  const int H = config_.hidden;
  const auto hidden_all = gru ? wrap(r.actor_hidden.data(), {S, N * H}) : torch::Tensor();
  const auto starts_all = gru ? wrap(r.starts.data(), {S, N}) : torch::Tensor();
  for (int epoch = 0; epoch < config_.epochs; ++epoch) {
    // The epoch's minibatches, each a list of world steps (rows t * B + b of the rollout).
    // Feedforward actor: shuffled world steps. GRU actor: shuffled chunks of gru_chunk
    // consecutive steps of one world, listed time-major (step 0 of every chunk of the batch,
    // then step 1, ...) as act() takes sequences; chunk_first[i] are the rows of their step 0.
    std::vector<std::vector<std::int64_t>> minibatches, chunk_first;
    if (!gru) {
      std::vector<std::int64_t> order(S);
      std::iota(order.begin(), order.end(), 0);
      std::shuffle(order.begin(), order.end(), rng_);
      for (int start = 0; start < S; start += steps_per_batch) {
        minibatches.emplace_back(order.begin() + start,
                             order.begin() + std::min(S, start + steps_per_batch));
      }
    } else {
      const int L = config_.gru_chunk;
      const int units = (T / L) * B;
      const int units_per_batch = std::max(1, config_.minibatch / (N * L * W));
      std::vector<std::int64_t> order(units);
      std::iota(order.begin(), order.end(), 0);
      std::shuffle(order.begin(), order.end(), rng_);
      for (int start = 0; start < units; start += units_per_batch) {
        const int m = std::min(units_per_batch, units - start);
        std::vector<std::int64_t> steps;
        steps.reserve(static_cast<std::size_t>(L) * m);
        for (int t = 0; t < L; ++t) {
          for (int j = 0; j < m; ++j) {
            const auto u = order[static_cast<std::size_t>(start + j)];
            steps.push_back(((u / B) * L + t) * B + u % B);
          }
        }
        chunk_first.emplace_back(steps.begin(), steps.begin() + m);
        minibatches.push_back(std::move(steps));
      }
    }
    // Data parallel: rank r's losses are means over its live samples; weighted by
    // W * live_r / live_all, their average gradient is the gradient over the union.
    std::vector<double> live_in_batch;
    if (W > 1) {
      for (const auto& steps : minibatches) {
        double live = 0.0;
        for (const auto s_i : steps) {
          for (int a = 0; a < N; ++a) live += r.alive[static_cast<std::size_t>(s_i) * N + a];
        }
        live_in_batch.push_back(live);
      }
      const auto mine = live_in_batch;
      comm_->allreduce_sum(&live_in_batch);
      for (std::size_t b = 0; b < mine.size(); ++b) {
        live_in_batch[b] = live_in_batch[b] > 0.0 ? W * mine[b] / live_in_batch[b] : 0.0;
      }
    }
    for (std::size_t bi = 0; bi < minibatches.size(); ++bi) {
      auto& steps = minibatches[bi];
      const int m = static_cast<int>(steps.size());
      auto idx = torch::from_blob(steps.data(), {m}, torch::kInt64);
      const auto view =
          view_all.index_select(0, idx).view({m * N, V, V, C}).permute({0, 3, 1, 2});
      const auto feats = feat_all.index_select(0, idx).view({m * N, F});
      const auto act = act_all.index_select(0, idx).view({m * N});
      const auto old_lp = lp_all.index_select(0, idx).view({m * N});
      const auto adv = advantage.index_select(0, idx).view({m * N});
      const auto ret = ret_all.index_select(0, idx).view({m * N});
      const auto old_v = val_all.index_select(0, idx).view({m * N});
      const auto mask = alive_all.index_select(0, idx).view({m * N});
      auto labels = label_all.index_select(0, idx).view({m * N, env::kNumActions});
      if (targets == 1) labels = labels.narrow(1, static_cast<int>(env::Action::kStay), 1);

      torch::Tensor h0, starts;
      if (gru) {
        h0 = hidden_all
                 .index_select(0, torch::from_blob(chunk_first[bi].data(),
                                                   {static_cast<std::int64_t>(
                                                       chunk_first[bi].size())},
                                                   torch::kInt64))
                 .view({-1, H});
        starts = starts_all.index_select(0, idx).view({m * N});
      }
      auto out = net_->act(view, feats, h0, starts);
      const auto logp_all = log_softmax_last(out.action_logits);
      const auto new_lp = logp_all.gather(1, act.unsqueeze(1)).squeeze(1);
      const auto entropy = -(logp_all.exp() * logp_all).sum(1);
      const auto terms = clipped_policy_loss(new_lp, old_lp, adv, mask, config_.clip);
      const auto value = net_->value(out.features, mask, N);
      const auto v_loss = clipped_value_loss(value, old_v, ret, mask, config_.value_clip);
      // Cross-entropy of the cause head on the labels of its targets: -log p(label).
      const auto ce =
          -out.cause_log_probs.gather(2, labels.unsqueeze(2)).squeeze(2).mean(1);
      const auto cause_loss = masked_mean(ce, mask);
      const auto ent_mean = masked_mean(entropy, mask);
      // MACPO's actors moved in the trust-region step; here only encoder, cause head, critics.
      auto loss = config_.value_coef * v_loss + config_.cause_loss_coef * cause_loss;
      if (!macpo) loss = loss + terms.loss - config_.entropy_coef * ent_mean;
      torch::Tensor cv_loss;
      if (cost_critic) {
        const auto cret = cret_all.index_select(0, idx).view({m * N});
        const auto old_cv = cval_all.index_select(0, idx).view({m * N});
        const auto cvalue = net_->value(out.features, mask, N, true);
        cv_loss = clipped_value_loss(cvalue, old_cv, cret, mask, config_.value_clip);
        loss = loss + config_.value_coef * cv_loss;
      }
      const double weight = W > 1 ? live_in_batch[bi] : 1.0;
      if (W > 1) loss = loss * weight;
      optimizer_->zero_grad();
      loss.backward();
      const auto& grads = optimizer_->gather_gradients();
      if (W > 1) comm_->allreduce_mean(grads);
      optimizer_->clip_gathered_norm(config_.max_grad_norm);
      optimizer_->step();

      torch::NoGradGuard no_grad;
      // weight = 1 in one process (exact); data parallel: the mean over the ranks is the mean
      // over the union.
      pl += weight * terms.loss.item<double>();
      vl += weight * v_loss.item<double>();
      ent += weight * ent_mean.item<double>();
      cl += weight * cause_loss.item<double>();
      kl += weight * terms.approx_kl.item<double>();
      cf += weight * terms.clip_fraction.item<double>();
      if (cost_critic) cvl += weight * cv_loss.item<double>();
      const auto pred = out.cause_logits.argmax(-1);
      acc += weight *
             masked_mean((pred == labels).to(torch::kFloat32).mean(1), mask).item<double>();
      ++batches;
    }
  }
  if (W > 1) {
    // Every rank ran the same number of minibatches: the mean of the ranks' means.
    std::vector<double> sums = {pl, vl, ent, cl, acc, kl, cf, cvl};
    comm_->allreduce_sum(&sums);
    for (double& v : sums) v /= W;
    pl = sums[0], vl = sums[1], ent = sums[2], cl = sums[3], acc = sums[4], kl = sums[5],
    cf = sums[6], cvl = sums[7];
  }
  if (batches > 0) {
    log->policy_loss = pl / batches;
    log->value_loss = vl / batches;
    log->entropy = ent / batches;
    log->cause_loss = cl / batches;
    log->cause_accuracy = acc / batches;
    if (!macpo) {
      log->approx_kl = kl / batches;
      log->clip_fraction = cf / batches;
    }
    log->cost_value_loss = cvl / batches;
  }
  log->lagrange_multiplier = lagrange_;
}

void Trainer::update_macpo_actors(IterationLog* log, const torch::Tensor& reward_advantage,
                                  const torch::Tensor& cost_advantage) {
  Rollout& r = *rollout_;
  const int N = config_.num_agents;
  const int S = r.T * config_.num_envs;
  const int A = env::kNumActions;
  const auto& layout = envs_->layout();
  const int obs = layout.observation_size();
  const int F = layout.features;
  const double delta = config_.kl_threshold;

  // The actors' inputs under the current encoder (unchanged since the rollout), detached.
  torch::Tensor features;
  {
    torch::NoGradGuard no_grad;
    std::vector<torch::Tensor> chunks;
    const int chunk = 256;
    for (int start = 0; start < S; start += chunk) {
      const int m = std::min(chunk, S - start);
      const auto view = wrap(&r.view[static_cast<std::size_t>(start) * N * obs],
                             {m * N, layout.channels, layout.view, layout.view});
      const auto feats = wrap(&r.features[static_cast<std::size_t>(start) * N * F], {m * N, F});
      chunks.push_back(net_->act(view, feats).features.view({m, N, -1}));
    }
    features = torch::cat(chunks, 0);
  }
  const auto old_lp = wrap(r.all_log_probs.data(), {S, N, A});
  const auto actions = wrap(r.action.data(), {S, N});
  const auto alive = wrap(r.alive.data(), {S, N});

  // c = J_c - limit, per agent and per step to match the per-step surrogates.
  double episode_cost = log->episode_cost, length = log->episode_length;
  if (log->episodes == 0) {
    double sum = 0.0;
    for (float c : r.cost) sum += c;
    length = config_.t_max;
    episode_cost = sum / (static_cast<double>(r.T) * config_.num_envs) * length;
  }
  const double c = (episode_cost - config_.cost_limit) / (N * std::max(1.0, length));

  std::vector<int> order(N);
  std::iota(order.begin(), order.end(), 0);
  std::shuffle(order.begin(), order.end(), rng_);
  auto compound = torch::ones({S});  // product of the ratios of the agents updated before
  int accepted = 0;
  double final_kl = 0.0;
  for (int agent : order) {
    const auto params = net_->actor_parameters(agent);
    const auto f = features.select(1, agent);
    const auto mask = alive.select(1, agent);
    const auto act = actions.select(1, agent).unsqueeze(1);
    const auto old_logits = old_lp.select(1, agent);
    const auto old_act_lp = old_logits.gather(1, act).squeeze(1);
    const auto adv_r = reward_advantage.select(1, agent);
    const auto adv_c = cost_advantage.select(1, agent);
    auto surrogates = [&](bool grad) {
      std::optional<torch::NoGradGuard> guard;
      if (!grad) guard.emplace();
      const auto logits = net_->head_logits(agent, f);
      const auto ratio =
          (log_softmax_last(logits).gather(1, act).squeeze(1) - old_act_lp).exp();
      return std::make_tuple(masked_mean(compound * ratio * adv_r, mask),
                             masked_mean(compound * ratio * adv_c, mask),
                             categorical_kl(old_logits, logits, mask), ratio);
    };
    auto [reward_surr, cost_surr, kl, ratio0] = surrogates(true);
    const auto g = -flat_gradient(reward_surr, params).detach();
    const auto b = flat_gradient(cost_surr, params).detach();
    const auto kl_grad = flat_gradient(kl, params, /*create_graph=*/true);
    auto fvp = [&](const torch::Tensor& v) {
      return fisher_vector_product(kl_grad, params, v, config_.cg_damping);
    };
    const auto v = conjugate_gradient(fvp, g, config_.cg_iters);
    const bool b_zero = b.dot(b).item<double>() < 1e-12;
    const auto w = b_zero ? torch::zeros_like(b) : conjugate_gradient(fvp, b, config_.cg_iters);
    const double q = g.dot(v).item<double>(), rr = g.dot(w).item<double>(),
                 ss = b.dot(w).item<double>();
    const CpoDual dual = solve_cpo_dual(q, rr, ss, c, delta, b_zero);
    const auto step = cpo_step(dual, v, w, ss, delta);

    const Surrogates before{reward_surr.item<double>(), cost_surr.item<double>(), 0.0};
    const auto search = cpo_line_search(
        params, step, dual.which, c, before, delta, config_.line_search_steps,
        config_.line_search_fraction, [&] {
          const auto [reward1, cost1, kl1, ratio1] = surrogates(false);
          return Surrogates{reward1.item<double>(), cost1.item<double>(), kl1.item<double>()};
        });
    if (search.accepted) {
      ++accepted;
      final_kl += search.at.kl;
    }
    auto [reward2, cost2, kl2, ratio2] = surrogates(false);
    compound = compound * ratio2.detach();
  }
  log->trust_region_accepted = static_cast<double>(accepted) / N;
  log->approx_kl = accepted > 0 ? final_kl / accepted : 0.0;
}

IterationLog Trainer::iterate() {
  const auto start = Clock::now();
  const double comm_before = comm_->seconds_in_collectives();
  IterationLog log;
  net_->train();
  collect(&log);
  if (config_.method == "mappo-lagrangian" && log.episodes > 0) {
    // Projected gradient ascent on the multiplier: lambda <- max(0, lambda + lr (J_c - delta)),
    // J_c the mean cost of the episodes that finished in this iteration.
    lagrange_ = std::max(0.0, lagrange_ + config_.lagrange_lr * (log.episode_cost -
                                                                 config_.cost_limit));
  }
  auto t = Clock::now();
  update(&log);
  log.time_update = seconds_since(t);
  t = Clock::now();
  observe_gathered_events();
  const CalibrationStep calib = semantics_.update();
  if (calib.changed) net_->fmea->set_tables(semantics_.current(), config_.severity_weights);
  log.time_calibration += seconds_since(t);
  log.calibration_kl = calib.kl_to_prior;
  log.calibration_max_change = calib.max_change_from_prior;
  log.calibration_truth_max_error = calib.max_error_to_truth;
  log.calibration_events = calib.buffered_events;
  ++iteration_;
  log.iteration = iteration_;
  log.agent_steps = agent_steps_;
  log.env_steps = agent_steps_ / config_.num_agents;
  log.time_comm = comm_->seconds_in_collectives() - comm_before;
  const double elapsed = seconds_since(start);
  log.agent_steps_per_second =
      elapsed > 0 ? static_cast<double>(rollout_->T) * rollout_->K * comm_->size() / elapsed : 0.0;
  return log;
}

void Trainer::write_log(const IterationLog& log) const {
  namespace fs = std::filesystem;
  fs::create_directories(config_.out);
  const std::string csv = config_.out + "/train.csv";
  const bool fresh = !fs::exists(csv) || fs::file_size(csv) == 0;
  std::ofstream out(csv, std::ios::app);
  const auto& cols = iteration_log_columns();
  const auto vals = iteration_log_values(log);
  if (fresh) {
    for (std::size_t i = 0; i < cols.size(); ++i) out << (i ? "," : "") << cols[i];
    out << "\n";
  }
  out << std::setprecision(8);
  for (std::size_t i = 0; i < vals.size(); ++i) out << (i ? "," : "") << vals[i];
  out << "\n";
  nlohmann::json j = nlohmann::json::object();
  for (std::size_t i = 0; i < cols.size(); ++i) j[cols[i]] = vals[i];
  j["method"] = config_.method;
  std::ofstream(config_.out + "/train.jsonl", std::ios::app) << j.dump() << "\n";
}

void Trainer::set_total_agent_steps(std::int64_t total) {
  if (total <= 0) {
    throw std::invalid_argument("total agent-steps must be > 0, got " + std::to_string(total));
  }
  config_.total_agent_steps = total;
}

IterationLog Trainer::train(bool quiet) {
  const auto start = Clock::now();
  const std::int64_t start_steps = agent_steps_;
  IterationLog last;
  while (agent_steps_ < config_.total_agent_steps) {
    last = iterate();
    const bool lead = comm_->rank() == 0;
    if (lead) write_log(last);
    if (!std::isfinite(last.policy_loss) || !std::isfinite(last.value_loss) ||
        !std::isfinite(last.cause_loss) || !std::isfinite(last.cost_value_loss) ||
        !std::isfinite(lagrange_) || !std::isfinite(last.calibration_kl)) {
      throw std::runtime_error("non-finite loss at iteration " + std::to_string(iteration_) +
                               " (agent step " + std::to_string(agent_steps_) + "): policy " +
                               std::to_string(last.policy_loss) + ", value " +
                               std::to_string(last.value_loss) + ", cause " +
                               std::to_string(last.cause_loss) + ", cost value " +
                               std::to_string(last.cost_value_loss) + ", lambda " +
                               std::to_string(lagrange_) + ", calibration KL " +
                               std::to_string(last.calibration_kl) +
                               "; the last good checkpoint is in " + config_.out + "/checkpoint");
    }
    for (const auto& p : net_->parameters()) {
      if (!torch::isfinite(p).all().item<bool>()) {
        throw std::runtime_error("non-finite network parameter at iteration " +
                                 std::to_string(iteration_) + "; the last good checkpoint is in " +
                                 config_.out + "/checkpoint");
      }
    }
    if (config_.checkpoint_every > 0 && iteration_ % config_.checkpoint_every == 0) {
      save_checkpoint(config_.out + "/checkpoint");
    }
    if (!quiet && lead && (iteration_ % config_.log_every == 0)) {
      const double elapsed = seconds_since(start);
      const double rate = elapsed > 0 ? (agent_steps_ - start_steps) / elapsed : 0.0;
      const double eta = rate > 0 ? (config_.total_agent_steps - agent_steps_) / rate : -1;
      std::ostringstream line;
      line << "[" << config_.method << "] iter " << iteration_ << " | " << agent_steps_
                << "/" << config_.total_agent_steps << " agent-steps ("
                << std::fixed << std::setprecision(1)
                << 100.0 * agent_steps_ / config_.total_agent_steps << "%) | "
                << std::setprecision(0) << rate << " steps/s | ETA " << human_duration(eta);
      if (last.episodes > 0) {
        line << " | " << last.episodes << " episodes: cov " << std::setprecision(3)
                  << last.safe_coverage << " viol " << std::setprecision(1) << last.violations
                  << " risk " << std::setprecision(2) << last.true_risk;
      } else {
        line << " | no episode ended";
      }
      if (semantics_.calibrating()) {
        line << " | calib KL " << std::setprecision(3) << last.calibration_kl
                  << ", max error to truth " << last.calibration_truth_max_error;
      }
      line << "\n";
      std::cerr << line.str();
    }
  }
  save_checkpoint(config_.out + "/checkpoint");
  return last;
}

void Trainer::trim_logs() const {
  // Rows logged after the checkpoint was written would otherwise appear twice after a resume.
  namespace fs = std::filesystem;
  for (const char* name : {"train.csv", "train.jsonl"}) {
    const std::string path = config_.out + "/" + name;
    if (!fs::exists(path)) continue;
    std::istringstream in(semantics::read_file(path));
    std::string line, kept;
    bool header = std::string(name) == "train.csv";
    while (std::getline(in, line)) {
      if (line.empty()) continue;
      int iteration = 0;
      if (header) {
        header = false;
      } else if (line.front() == '{') {
        iteration = nlohmann::json::parse(line).value("iteration", 0);
      } else {
        iteration = std::stoi(line.substr(0, line.find(',')));
      }
      if (iteration <= iteration_) kept += line + "\n";
    }
    semantics::write_file_atomic(path, kept);
  }
}

std::uint64_t Trainer::parameter_hash() const {
  std::uint64_t h = 1469598103934665603ull;
  auto mix = [&](const torch::Tensor& t) {
    const auto c = t.detach().contiguous().to(torch::kFloat32);
    const auto* bytes = static_cast<const unsigned char*>(c.data_ptr());
    for (std::int64_t i = 0; i < c.numel() * 4; ++i) {
      h ^= bytes[i];
      h *= 1099511628211ull;
    }
  };
  for (const auto& p : net_->parameters()) mix(p);
  for (const auto& b : net_->buffers()) mix(b);
  return h;
}

}  // namespace fmea::policy

namespace fmea::policy {
namespace {

void write_json_atomic(const std::string& path, const nlohmann::json& j) {
  semantics::write_file_atomic(path, j.dump(2) + "\n");
}

std::string rng_state(const std::mt19937_64& rng) {
  std::ostringstream o;
  o << rng;
  return o.str();
}

// The worlds of rank R in a checkpoint (rank 0's keep the one-process name).
std::string env_state_file(int rank) {
  return rank == 0 ? "env.bin" : "env.rank" + std::to_string(rank) + ".bin";
}

// The GRU actor's state of rank R's streams in a checkpoint.
std::string actor_state_file(int rank) {
  return rank == 0 ? "actor_state.bin" : "actor_state.rank" + std::to_string(rank) + ".bin";
}

constexpr char kActorStateMagic[8] = {'F', 'M', 'E', 'A', 'G', 'R', 'U', '1'};

}  // namespace

// "FMEAGRU1", int64 streams K, int64 width H, K * H float32 states, K float32 episode starts.
std::string Trainer::actor_state_bytes() const {
  const std::int64_t k = actor_state_.size(0), h = actor_state_.size(1);
  const auto state = actor_state_.contiguous();
  std::string bytes(kActorStateMagic, sizeof kActorStateMagic);
  bytes.append(reinterpret_cast<const char*>(&k), sizeof k);
  bytes.append(reinterpret_cast<const char*>(&h), sizeof h);
  bytes.append(reinterpret_cast<const char*>(state.data_ptr<float>()),
               sizeof(float) * static_cast<std::size_t>(k * h));
  bytes.append(reinterpret_cast<const char*>(episode_start_.data()),
               sizeof(float) * episode_start_.size());
  return bytes;
}

void Trainer::load_actor_state(const std::string& bytes, const std::string& where) {
  const std::int64_t k = actor_state_.size(0), h = actor_state_.size(1);
  const std::size_t expected = sizeof kActorStateMagic + 2 * sizeof(std::int64_t) +
                               sizeof(float) * static_cast<std::size_t>(k * h + k);
  std::int64_t file_k = -1, file_h = -1;
  if (bytes.size() >= sizeof kActorStateMagic + 2 * sizeof(std::int64_t)) {
    std::memcpy(&file_k, bytes.data() + sizeof kActorStateMagic, sizeof file_k);
    std::memcpy(&file_h, bytes.data() + sizeof kActorStateMagic + sizeof file_k, sizeof file_h);
  }
  if (bytes.compare(0, sizeof kActorStateMagic, kActorStateMagic, sizeof kActorStateMagic) != 0) {
    throw std::runtime_error(where + ": not a GRU actor state (bad magic)");
  }
  if (file_k != k || file_h != h || bytes.size() != expected) {
    throw std::runtime_error(where + ": GRU actor state of " + std::to_string(file_k) +
                             " streams x " + std::to_string(file_h) + " units, " +
                             std::to_string(bytes.size()) + " bytes; this run has " +
                             std::to_string(k) + " x " + std::to_string(h) + " (" +
                             std::to_string(expected) + " bytes)");
  }
  const char* p = bytes.data() + sizeof kActorStateMagic + 2 * sizeof(std::int64_t);
  actor_state_ = torch::empty({k, h});
  std::memcpy(actor_state_.data_ptr<float>(), p, sizeof(float) * static_cast<std::size_t>(k * h));
  std::memcpy(episode_start_.data(), p + sizeof(float) * static_cast<std::size_t>(k * h),
              sizeof(float) * static_cast<std::size_t>(k));
}

void Trainer::save_checkpoint(const std::string& dir) const {
  namespace fs = std::filesystem;
  // Everything but the worlds is identical on every rank; the worlds come to rank 0.
  const std::vector<std::string> env_states = comm_->size() == 1
                                                  ? std::vector<std::string>{envs_->save_state()}
                                                  : comm_->allgather(envs_->save_state());
  std::vector<std::string> actor_states;
  if (config_.actor_gru) {
    actor_states = comm_->size() == 1 ? std::vector<std::string>{actor_state_bytes()}
                                      : comm_->allgather(actor_state_bytes());
  }
  if (comm_->rank() != 0) return;
  const fs::path target(dir);
  const fs::path tmp = target.string() + ".tmp";
  const fs::path old = target.string() + ".old";
  std::error_code ec;
  fs::remove_all(tmp, ec);
  fs::create_directories(tmp);
  torch::save(net_, (tmp / "model.pt").string());
  optimizer_->save((tmp / "optimizer.pt").string());
  write_json_atomic((tmp / "config.json").string(), config_to_json(config_));
  semantics::save_graph(semantics::graph_from_tables(semantics_.current()),
                        (tmp / "semantics.json").string());
  semantics_.save_buffer((tmp / "calibration_buffer.jsonl").string());
  for (std::size_t r = 0; r < env_states.size(); ++r) {
    semantics::write_file_atomic((tmp / env_state_file(static_cast<int>(r))).string(),
                                 env_states[r]);
  }
  for (std::size_t r = 0; r < actor_states.size(); ++r) {
    semantics::write_file_atomic((tmp / actor_state_file(static_cast<int>(r))).string(),
                                 actor_states[r]);
  }
  nlohmann::json state = {
      {"iteration", iteration_},
      {"agent_steps", agent_steps_},
      {"rng", rng_state(rng_)},
      {"value_norm", {value_norm_.count(), value_norm_.mean(), value_norm_.m2()}},
      {"cost_norm", {cost_norm_.count(), cost_norm_.mean(), cost_norm_.m2()}},
      {"lagrange", lagrange_},
      {"world_size", comm_->size()},
  };
  write_json_atomic((tmp / "state.json").string(), state);
  // Switch folders last, so a crash leaves either the old or the new checkpoint whole.
  fs::remove_all(old, ec);
  if (fs::exists(target)) fs::rename(target, old);
  fs::rename(tmp, target);
  fs::remove_all(old, ec);
}

std::unique_ptr<Trainer> Trainer::resume(const std::string& dir,
                                         std::shared_ptr<Communicator> comm) {
  namespace fs = std::filesystem;
  for (const char* f : {"model.pt", "optimizer.pt", "config.json", "state.json", "semantics.json",
                        "env.bin", "calibration_buffer.jsonl"}) {
    if (!fs::exists(fs::path(dir) / f)) {
      throw std::runtime_error(dir + ": not a checkpoint (missing " + f + ")");
    }
  }
  TrainConfig config = load_config_file(dir + "/config.json");
  auto trainer = std::make_unique<Trainer>(config, std::move(comm));
  const auto state = nlohmann::json::parse(semantics::read_file(dir + "/state.json"));
  const int world_size = state.value("world_size", 1);
  if (world_size != trainer->comm_->size()) {
    throw std::runtime_error(dir + ": checkpoint of a run with " + std::to_string(world_size) +
                             " processes; resume it with as many (this run has " +
                             std::to_string(trainer->comm_->size()) + ")");
  }
  torch::load(trainer->net_, dir + "/model.pt");
  trainer->optimizer_->load(dir + "/optimizer.pt");
  trainer->semantics_.set_current(
      semantics::tables_from_graph(semantics::load_graph(dir + "/semantics.json")));
  trainer->semantics_.load_buffer(dir + "/calibration_buffer.jsonl");
  trainer->envs_->load_state(
      semantics::read_file(dir + "/" + env_state_file(trainer->comm_->rank())));
  if (config.actor_gru) {
    const auto file = dir + "/" + actor_state_file(trainer->comm_->rank());
    if (!fs::exists(file)) {
      throw std::runtime_error(dir + ": not a checkpoint of a GRU actor run (missing " +
                               actor_state_file(trainer->comm_->rank()) + ")");
    }
    trainer->load_actor_state(semantics::read_file(file), file);
  }
  trainer->iteration_ = state.at("iteration").get<int>();
  trainer->agent_steps_ = state.at("agent_steps").get<std::int64_t>();
  std::istringstream(state.at("rng").get<std::string>()) >> trainer->rng_;
  const auto vn = state.at("value_norm");
  trainer->value_norm_.set_state(vn[0].get<double>(), vn[1].get<double>(), vn[2].get<double>());
  const auto cn = state.at("cost_norm");
  trainer->cost_norm_.set_state(cn[0].get<double>(), cn[1].get<double>(), cn[2].get<double>());
  trainer->lagrange_ = state.at("lagrange").get<double>();
  trainer->net_->fmea->set_tables(trainer->semantics_.current(), config.severity_weights);
  trainer->comm_->broadcast(trainer->net_->parameters());
  if (trainer->comm_->rank() == 0) trainer->trim_logs();
  return trainer;
}

}  // namespace fmea::policy
