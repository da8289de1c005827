// MACPO's actor step (trainer.hpp): the per-agent sequential trust-region update of the actor
// heads (HAPPO-style ordering and compound ratios, CPO's dual and line search; trust_region.hpp).
#include "fmea/policy/rollout.hpp"
#include "fmea/policy/trainer.hpp"

#include "acting.hpp"

#include <torch/torch.h>

#include <algorithm>
#include <numeric>
#include <optional>
#include <tuple>

namespace fmea::policy {

using internal::wrap;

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

}  // namespace fmea::policy
