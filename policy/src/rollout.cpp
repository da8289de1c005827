// The collection step of the trainer (trainer.hpp): B worlds x T steps with the current policy,
// one batched forward for all agents of all worlds per step, the shaped reward, the truncation
// bootstrap and the episode statistics.
#include "fmea/policy/rollout.hpp"
#include "fmea/policy/trainer.hpp"

#include "acting.hpp"
#include "clock.hpp"
#include "data_parallel.hpp"

#include <torch/torch.h>

#include <algorithm>
#include <cstring>

namespace fmea::policy {

using internal::Clock;
using internal::seconds_since;
using internal::wrap;

void Rollout::allocate(int steps, int streams, int obs_size, int feature_size, int num_actions,
                       int gru_hidden, int worlds, int state_grid_size, int state_feature_size) {
  T = steps;
  K = streams;
  const auto tk = static_cast<std::size_t>(T) * K;
  const auto tb = static_cast<std::size_t>(T) * worlds;
  state_grid.assign(tb * state_grid_size, 0.0f);
  state_features.assign(tb * state_feature_size, 0.0f);
  actor_hidden.assign(tk * gru_hidden, 0.0f);
  starts.assign(gru_hidden > 0 ? tk : 0, 0.0f);
  view.assign(tk * obs_size, 0.0f);
  features.assign(tk * feature_size, 0.0f);
  for (auto* v : {&log_prob, &reward, &task_reward, &cost, &violation, &nonterminal, &alive, &risk,
                  &shaping_risk, &advantages, &returns, &cost_advantages, &cost_returns,
                  &norm_value, &norm_cost_value}) {
    v->assign(tk, 0.0f);
  }
  value.assign(tk + K, 0.0f);
  cost_value.assign(tk + K, 0.0f);
  action.assign(tk, 0);
  all_log_probs.assign(tk * num_actions, 0.0f);
  labels.assign(tk * num_actions, 0);
}

void Trainer::collect(IterationLog* log) {
  Rollout& r = *rollout_;
  const int N = config_.num_agents;
  const int K = r.K;
  const auto& layout = envs_->layout();
  const int obs = layout.observation_size();
  const int F = layout.features;
  const int targets = shape_.num_targets;
  const bool per_target = targets > 1;
  const bool relative_shaping = config_.shaping_reference == "cheapest-cause";
  const bool cost_critic = shape_.cost_critic;
  // The shaping weights of this iteration (TrainConfig::shaping_warmup ramps them from 0).
  const double ramp =
      config_.shaping_warmup > 0
          ? std::min(1.0, static_cast<double>(agent_steps_) /
                              static_cast<double>(config_.shaping_warmup))
          : 1.0;
  const float beta = static_cast<float>(config_.beta * ramp);
  const float penalty_beta = static_cast<float>(config_.penalty_beta * ramp);
  std::vector<int> actions(K);
  double module_risk_sum = 0.0, live = 0.0;
  double ret = 0.0, cov = 0.0, viol = 0.0, risk = 0.0, length = 0.0;
  int episodes = 0;
  double t_env = 0.0, t_inf = 0.0;

  const bool gru = config_.actor_gru;
  const int H = config_.hidden;
  const int B = config_.num_envs;
  const bool central = shape_.centralized_critic;
  const int SG = layout.state_grid_size(), SF = layout.state_features;
  // `grid`, `state`: the B worlds' global state (read by the centralized critic only);
  // `hidden`, `starts`: the GRU actor's state and episode starts, as act() takes them
  // (undefined: feedforward actor, or only the values are wanted).
  auto evaluate_values = [&](const float* view, const float* feats, const float* alive,
                             const float* grid, const float* state, float* value_out,
                             float* cost_out, PolicyOutput* out,
                             const torch::Tensor& hidden = {}, const torch::Tensor& starts = {}) {
    torch::InferenceMode guard;
    auto o = net_->act(wrap(view, {K, layout.channels, layout.view, layout.view}),
                       wrap(feats, {K, F}), hidden, starts);
    auto alive_t = wrap(alive, {K});
    torch::Tensor grid_t, state_t;
    if (central) {
      grid_t = wrap(grid, {B, layout.state_channels, layout.height, layout.width});
      state_t = wrap(state, {B, SF});
    }
    auto v = net_->value(o.features, alive_t, N, grid_t, state_t).contiguous();
    std::memcpy(value_out, v.data_ptr<float>(), sizeof(float) * K);
    if (cost_out) {
      auto c = net_->value(o.features, alive_t, N, grid_t, state_t, true).contiguous();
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
    const auto world_off = static_cast<std::size_t>(t) * B;
    if (central) {
      std::memcpy(&r.state_grid[world_off * SG], envs_->state_grid().data(),
                  sizeof(float) * B * SG);
      std::memcpy(&r.state_features[world_off * SF], envs_->state_features().data(),
                  sizeof(float) * B * SF);
    }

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
                    central ? &r.state_grid[world_off * SG] : nullptr,
                    central ? &r.state_features[world_off * SF] : nullptr, &r.norm_value[off],
                    cost_critic ? &r.norm_cost_value[off] : nullptr, &out, hidden, starts);
    if (gru) actor_state_ = out.hidden;
    const auto log_probs = log_softmax_last(out.action_logits).contiguous();
    const auto risk_t = out.risk.contiguous();
    // What the shaping charges per target: rho, or its excess over the cheapest cause's.
    const auto charged_t =
        relative_shaping ? net_->risk_above_cheapest_cause(out).contiguous() : risk_t;
    const float* lp = log_probs.data_ptr<float>();
    const float* rk = risk_t.data_ptr<float>();
    const float* ch = charged_t.data_ptr<float>();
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
      const int target = per_target ? k * targets + a : k * targets;
      r.risk[off + k] = rk[target];
      r.shaping_risk[off + k] = ch[target];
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
      float shaped = task - beta * r.shaping_risk[off + k] - penalty_beta * violations[k];
      r.task_reward[off + k] = task;
      r.cost[off + k] = costs[k];
      r.violation[off + k] = violations[k];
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
                      final_alive.data(), envs_->final_state_grid().data(),
                      envs_->final_state_features().data(), v.data(),
                      cost_critic ? c.data() : nullptr, nullptr);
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
      gathered_events_->add_step(envs_->events());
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
                    envs_->alive().data(), envs_->state_grid().data(),
                    envs_->state_features().data(), v.data(), cost_critic ? c.data() : nullptr,
                    nullptr);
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
  if (comm_->size() == 1 || !semantics_.calibrating()) return;
  semantics_.observe(internal::gather_events(*comm_, *gathered_events_));
  gathered_events_->clear();
}

}  // namespace fmea::policy
