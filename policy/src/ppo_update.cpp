// The PPO update of the trainer (trainer.hpp): GAE and value normalization, then epochs x
// minibatches of the clipped surrogate, the clipped value loss(es), the cause-belief
// cross-entropy and the entropy bonus, with one clipped Adam step per minibatch. MACPO's actor
// step is in macpo_step.cpp.
#include "fmea/policy/rollout.hpp"
#include "fmea/policy/trainer.hpp"

#include "acting.hpp"
#include "data_parallel.hpp"

#include <torch/torch.h>

#include <algorithm>
#include <numeric>

namespace fmea::policy {

using internal::wrap;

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
  {
    const auto sums = explained_variance_sums(r.value.data(), r.returns.data(), r.alive.data(), tk);
    std::vector<double> all(sums.begin(), sums.end());
    if (comm_->size() > 1) comm_->allreduce_sum(&all);
    log->explained_variance =
        explained_variance_from_sums({all[0], all[1], all[2], all[3], all[4]});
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
  const bool central = shape_.centralized_critic;
  const int SG = layout.state_grid_size(), SF = layout.state_features;
  const auto grid_all = central ? wrap(r.state_grid.data(), {S, SG}) : torch::Tensor();
  const auto state_all = central ? wrap(r.state_features.data(), {S, SF}) : torch::Tensor();

  // Advantage: reward advantage, minus lambda * cost advantage for MAPPO-Lagrangian.
  auto advantage = adv_all.clone();
  if (config_.constraint == ConstraintKind::kLagrangian) {
    advantage = advantage - lagrange_ * cadv_all;
  }
  if (config_.normalize_advantages) {
    const auto flat = advantage.view({-1});
    const auto mask = alive_all.reshape({-1});
    advantage = (comm_->size() == 1 ? normalize_masked(flat, mask)
                                    : internal::normalize_masked_global(*comm_, flat, mask))
                    .view({S, N});
  }

  const bool macpo = config_.constraint == ConstraintKind::kTrustRegion;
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
      minibatches = minibatch_schedule(S, steps_per_batch, rng_);
    } else {
      const int L = config_.gru_chunk;
      const int units = (T / L) * B;
      const int units_per_batch = std::max(1, config_.minibatch / (N * L * W));
      for (const auto& chunk_units : minibatch_schedule(units, units_per_batch, rng_)) {
        const auto m = static_cast<int>(chunk_units.size());
        std::vector<std::int64_t> steps;
        steps.reserve(static_cast<std::size_t>(L) * m);
        for (int t = 0; t < L; ++t) {
          for (const auto u : chunk_units) steps.push_back(((u / B) * L + t) * B + u % B);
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
      torch::Tensor grid, state;
      if (central) {
        grid = grid_all.index_select(0, idx).view(
            {m, layout.state_channels, layout.height, layout.width});
        state = state_all.index_select(0, idx);
      }
      const auto logp_all = log_softmax_last(out.action_logits);
      const auto new_lp = logp_all.gather(1, act.unsqueeze(1)).squeeze(1);
      const auto entropy = -(logp_all.exp() * logp_all).sum(1);
      const auto terms = clipped_policy_loss(new_lp, old_lp, adv, mask, config_.clip);
      const auto value = net_->value(out.features, mask, N, grid, state);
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
        const auto cvalue = net_->value(out.features, mask, N, grid, state, true);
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

}  // namespace fmea::policy
