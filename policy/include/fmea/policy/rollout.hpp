// Rollout: the storage of one training iteration's experience, [T, K] per quantity with K = B * N
// agent streams (row t * K + b * N + i is agent i of world b at step t), written by the trainer's
// collection step and read by its update. Public so that a test or a tool can look at what the
// last iteration collected (Trainer::last_rollout()). This header does not depend on LibTorch.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

namespace fmea::policy {

struct Rollout {
  int T = 0;  // steps
  int K = 0;  // agent streams (B * N)
  // Inputs of step t as the policy saw them: views [T, K, C, V, V], features [T, K, F], alive
  // [T, K] (1/0), the cause head's labels [T, K, 5] (next-cell classes).
  std::vector<float> view, features, alive;
  // The worlds' global state for the centralized critic: grid [T, B, K + 2, H, W] and features
  // [T, B, 2 + 6 N] (vec_env.hpp); empty with the pooled critic.
  std::vector<float> state_grid, state_features;
  std::vector<std::int64_t> labels;
  // The behaviour policy: chosen action, its log-probability, every action's [T, K, A].
  std::vector<std::int64_t> action;
  std::vector<float> log_prob, all_log_probs;
  // Critic outputs: value and cost_value [T + 1, K] (denormalized; row T bootstraps after the
  // last step), norm_value and norm_cost_value [T, K] (what the critics output).
  std::vector<float> value, cost_value, norm_value, norm_cost_value;
  // What the step gave: the team task reward, the FMEA layer's risk rho of the chosen move and
  // what the shaping charges for it (rho, or with shaping_reference "cheapest-cause" its excess
  // over the cheapest cause's, ActorCriticImpl::risk_above_cheapest_cause), the violation flag
  // and the true cost, and the reward the learner optimizes:
  //   reward = task_reward - beta * shaping_risk - penalty_beta * violation
  //            (+ gamma * V(final observation) where the episode was truncated at this step and
  //             the agent was still active; cost likewise with cost_gamma and the cost critic)
  std::vector<float> task_reward, risk, shaping_risk, violation, cost, reward;
  // 0 where the agent's stream ended at this step (termination, truncation, or its abort).
  std::vector<float> nonterminal;
  // GAE results (filled by the update).
  std::vector<float> advantages, returns, cost_advantages, cost_returns;
  // GRU actor: [T, K, H] the state the previous step left (act() zeroes it where the episode
  // begins) and [T, K] 1 where step t began an episode; empty for the feedforward actor.
  std::vector<float> actor_hidden, starts;

  void allocate(int steps, int streams, int obs_size, int feature_size, int num_actions,
                int gru_hidden, int worlds, int state_grid_size, int state_feature_size);
};

}  // namespace fmea::policy
