#include "fmea/policy/ppo.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>

#include <torch/torch.h>

#include <cmath>

namespace fmea::policy {

void compute_gae(const float* rewards, const float* values, const float* nonterminal, int T,
                 int K, float gamma, float lambda, float* advantages, float* returns) {
  for (int k = 0; k < K; ++k) {
    float next_adv = 0.0f;
    for (int t = T - 1; t >= 0; --t) {
      const int i = t * K + k;
      const float nt = nonterminal[i];
      const float delta = rewards[i] + gamma * values[(t + 1) * K + k] * nt - values[i];
      next_adv = delta + gamma * lambda * nt * next_adv;
      advantages[i] = next_adv;
      returns[i] = next_adv + values[i];
    }
  }
}

torch::Tensor masked_mean(const torch::Tensor& x, const torch::Tensor& mask) {
  return (x * mask).sum() / mask.sum().clamp_min(1.0);
}

torch::Tensor normalize_masked(const torch::Tensor& x, const torch::Tensor& mask) {
  const auto mean = masked_mean(x, mask);
  const auto var = masked_mean((x - mean).pow(2), mask);
  return (x - mean) / (var.sqrt() + 1e-8) * mask;
}

PolicyLossTerms clipped_policy_loss(const torch::Tensor& new_log_prob,
                                    const torch::Tensor& old_log_prob,
                                    const torch::Tensor& advantages, const torch::Tensor& mask,
                                    double clip) {
  const auto log_ratio = new_log_prob - old_log_prob;
  const auto ratio = log_ratio.exp();
  const auto surr1 = ratio * advantages;
  const auto surr2 = ratio.clamp(1.0 - clip, 1.0 + clip) * advantages;
  PolicyLossTerms t;
  t.loss = -masked_mean(torch::min(surr1, surr2), mask);
  torch::NoGradGuard no_grad;
  t.approx_kl = masked_mean((ratio - 1.0) - log_ratio, mask);
  t.clip_fraction = masked_mean(((ratio - 1.0).abs() > clip).to(torch::kFloat32), mask);
  return t;
}

torch::Tensor clipped_value_loss(const torch::Tensor& value, const torch::Tensor& old_value,
                                 const torch::Tensor& returns, const torch::Tensor& mask,
                                 double clip) {
  const auto clipped = old_value + (value - old_value).clamp(-clip, clip);
  const auto l1 = (value - returns).pow(2);
  const auto l2 = (clipped - returns).pow(2);
  return 0.5 * masked_mean(torch::max(l1, l2), mask);
}

void ValueNormalizer::update(const float* x, const float* mask, std::int64_t n) {
  double count = 0.0, sum = 0.0;
  for (std::int64_t i = 0; i < n; ++i) {
    if (mask[i] > 0.0f) {
      count += 1.0;
      sum += x[i];
    }
  }
  if (count == 0.0) return;
  const double mean = sum / count;
  double m2 = 0.0;
  for (std::int64_t i = 0; i < n; ++i) {
    if (mask[i] > 0.0f) m2 += (x[i] - mean) * (x[i] - mean);
  }
  merge(count, mean, m2);
}

void ValueNormalizer::merge(double count, double mean, double m2) {
  if (count == 0.0) return;
  const double total = count_ + count;
  const double delta = mean - mean_;
  mean_ += delta * count / total;
  m2_ += m2 + delta * delta * count_ * count / total;
  count_ = total;
}

float ValueNormalizer::std_() const {
  return static_cast<float>(std::sqrt(std::max(variance(), 1e-8)));
}

std::vector<std::vector<std::int64_t>> minibatch_schedule(std::int64_t units, std::int64_t target,
                                                          std::mt19937_64& rng) {
  std::vector<std::int64_t> order(static_cast<std::size_t>(units));
  std::iota(order.begin(), order.end(), 0);
  std::shuffle(order.begin(), order.end(), rng);
  const std::int64_t per = std::max<std::int64_t>(1, target);
  const std::int64_t n = std::max<std::int64_t>(1, std::min(units, (units + per / 2) / per));
  std::vector<std::vector<std::int64_t>> batches;
  batches.reserve(static_cast<std::size_t>(n));
  std::int64_t start = 0;
  for (std::int64_t b = 0; b < n; ++b) {
    const std::int64_t size = units / n + (b < units % n ? 1 : 0);
    batches.emplace_back(order.begin() + start, order.begin() + start + size);
    start += size;
  }
  return batches;
}

std::array<double, 5> explained_variance_sums(const float* values, const float* returns,
                                              const float* mask, std::int64_t n) {
  std::array<double, 5> sums{};
  for (std::int64_t i = 0; i < n; ++i) {
    if (mask[i] <= 0.0f) continue;
    const double r = returns[i], d = static_cast<double>(returns[i]) - values[i];
    sums[0] += 1;
    sums[1] += r;
    sums[2] += r * r;
    sums[3] += d;
    sums[4] += d * d;
  }
  return sums;
}

double explained_variance_from_sums(const std::array<double, 5>& s) {
  if (s[0] == 0) return std::nan("");
  const double var_r = s[2] / s[0] - (s[1] / s[0]) * (s[1] / s[0]);
  const double var_d = s[4] / s[0] - (s[3] / s[0]) * (s[3] / s[0]);
  return var_r > 0 ? 1.0 - var_d / var_r : std::nan("");
}

double explained_variance(const float* values, const float* returns, const float* mask,
                          std::int64_t n) {
  return explained_variance_from_sums(explained_variance_sums(values, returns, mask, n));
}

}  // namespace fmea::policy
