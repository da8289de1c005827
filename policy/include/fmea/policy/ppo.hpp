// The pieces of a PPO update, as free functions that tests can check against hand-computed cases.
#pragma once

#include <torch/types.h>

#include <array>
#include <cstdint>
#include <random>
#include <vector>

namespace fmea::policy {

// Generalized advantage estimation over T steps of K streams (row-major [T, K] arrays).
//   delta_t = r_t + gamma * V_{t+1} * nonterminal_t - V_t
//   A_t     = delta_t + gamma * lambda * nonterminal_t * A_{t+1}
//   R_t     = A_t + V_t
// `values` has T + 1 rows: row T is the bootstrap value after the last step. nonterminal_t is 0
// when the stream's episode ended at step t (the next row then belongs to a new episode); a
// truncated episode's bootstrap value is added to its last reward by the caller.
void compute_gae(const float* rewards, const float* values, const float* nonterminal, int T,
                 int K, float gamma, float lambda, float* advantages, float* returns);

struct PolicyLossTerms {
  torch::Tensor loss;       // scalar: -E[min(rho A, clip(rho) A)] over the mask
  torch::Tensor approx_kl;  // scalar, no grad: E[(rho - 1) - log rho]
  torch::Tensor clip_fraction;  // scalar, no grad: fraction with |rho - 1| > clip
};
// Clipped surrogate. All inputs [B]; `mask` is 1 for live samples (0 excludes them).
PolicyLossTerms clipped_policy_loss(const torch::Tensor& new_log_prob,
                                    const torch::Tensor& old_log_prob,
                                    const torch::Tensor& advantages, const torch::Tensor& mask,
                                    double clip);

// Clipped value loss 0.5 * E[max((V - R)^2, (V_old + clamp(V - V_old, -c, c) - R)^2)].
torch::Tensor clipped_value_loss(const torch::Tensor& value, const torch::Tensor& old_value,
                                 const torch::Tensor& returns, const torch::Tensor& mask,
                                 double clip);

// The minibatches of one epoch over `units` rows (world steps, or GRU chunks): a permutation of
// [0, units) drawn with `rng` (std::shuffle), cut into n = max(1, round(units / target))
// consecutive runs whose sizes differ by at most one (the first units % n are one longer), so
// that no Adam step is taken on a small remainder.
std::vector<std::vector<std::int64_t>> minibatch_schedule(std::int64_t units, std::int64_t target,
                                                          std::mt19937_64& rng);

// 1 - Var(returns - values) / Var(returns) over the masked entries (CleanRL's
// losses/explained_variance): 1 for a perfect critic, 0 for one that predicts the mean, NaN when
// the returns have no variance.
double explained_variance(const float* values, const float* returns, const float* mask,
                          std::int64_t n);
// The same from sums over the masked entries, {count, sum R, sum R^2, sum D, sum D^2} with
// D = R - V, which ranks of a data-parallel run can add up before the division.
std::array<double, 5> explained_variance_sums(const float* values, const float* returns,
                                              const float* mask, std::int64_t n);
double explained_variance_from_sums(const std::array<double, 5>& sums);

// Masked mean of x ([B]) over mask ([B], 1/0); 0 when the mask is empty.
torch::Tensor masked_mean(const torch::Tensor& x, const torch::Tensor& mask);

// (x - mean) / (std + 1e-8) over the masked entries; masked-out entries are set to 0.
torch::Tensor normalize_masked(const torch::Tensor& x, const torch::Tensor& mask);

// Running mean and variance of value targets (exact, merged batch by batch with Chan's
// formula), so the critic can predict normalized values as in MAPPO's value normalization.
class ValueNormalizer {
 public:
  void update(const float* x, const float* mask, std::int64_t n);
  // Merges a batch given by its count, mean and sum of squared deviations (Chan's formula).
  void merge(double count, double mean, double m2);
  float normalize(float x) const { return (x - static_cast<float>(mean_)) / std_(); }
  float denormalize(float x) const { return x * std_() + static_cast<float>(mean_); }
  double mean() const { return mean_; }
  double variance() const { return count_ > 1 ? m2_ / count_ : 1.0; }
  double count() const { return count_; }
  // For checkpoints.
  void set_state(double count, double mean, double m2) {
    count_ = count;
    mean_ = mean;
    m2_ = m2;
  }
  double m2() const { return m2_; }

 private:
  float std_() const;
  double count_ = 0.0, mean_ = 0.0, m2_ = 0.0;
};

}  // namespace fmea::policy
