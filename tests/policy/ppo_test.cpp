#include "fmea/policy/ppo.hpp"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

namespace fmea::policy {
namespace {

TEST(Gae, MatchesHandComputedTwoStreams) {
  // T = 3, K = 2. Stream 0 runs through; stream 1 ends its episode at t = 1.
  const float gamma = 0.9f, lambda = 0.8f;
  const std::vector<float> r = {1, 0, 0, 2, 1, 1};
  const std::vector<float> v = {0.5f, 1.0f, 0.2f, 0.4f, 0.1f, 0.3f, 0.6f, 0.7f};  // T + 1 rows
  const std::vector<float> nt = {1, 1, 1, 0, 1, 1};
  std::vector<float> adv(6), ret(6);
  compute_gae(r.data(), v.data(), nt.data(), 3, 2, gamma, lambda, adv.data(), ret.data());
  // Stream 0: deltas d2 = 1 + .9*.6 - .1 = 1.44; d1 = 0 + .9*.1 - .2 = -.11; d0 = 1 + .9*.2 - .5
  const double d0 = 1 + 0.9 * 0.2 - 0.5, d1 = 0 + 0.9 * 0.1 - 0.2, d2 = 1 + 0.9 * 0.6 - 0.1;
  const double a2 = d2, a1 = d1 + 0.72 * a2, a0 = d0 + 0.72 * a1;
  EXPECT_NEAR(adv[4], a2, 1e-6);
  EXPECT_NEAR(adv[2], a1, 1e-6);
  EXPECT_NEAR(adv[0], a0, 1e-6);
  // Stream 1: t = 1 is terminal, so A_1 = r_1 - V_1 and A_0 does not see past it.
  const double e2 = 1 + 0.9 * 0.7 - 0.3, e1 = 2 - 0.4, e0 = 0 + 0.9 * 0.4 - 1.0;
  EXPECT_NEAR(adv[5], e2, 1e-6);
  EXPECT_NEAR(adv[3], e1, 1e-6);
  EXPECT_NEAR(adv[1], e0 + 0.72 * e1, 1e-6);
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(ret[i], adv[i] + v[i], 1e-6);
}

TEST(Gae, LambdaOneGivesDiscountedReturnMinusValue) {
  const int T = 50;
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(-1, 1);
  std::vector<float> r(T), v(T + 1), nt(T, 1.0f), adv(T), ret(T);
  for (auto& x : r) x = u(rng);
  for (auto& x : v) x = u(rng);
  compute_gae(r.data(), v.data(), nt.data(), T, 1, 0.95f, 1.0f, adv.data(), ret.data());
  double g = v[T];
  for (int t = T - 1; t >= 0; --t) {
    g = r[t] + 0.95 * g;
    EXPECT_NEAR(ret[t], g, 1e-4) << "t = " << t;
  }
}

TEST(PolicyLoss, ClippedSurrogateHandValues) {
  // ratios e^{0.5} = 1.6487 (A = +1, clipped to 1.2), e^{-0.5} = 0.6065 (A = -2, clipped to 0.8),
  // e^{0.1} = 1.1052 (A = 3, not clipped); the fourth sample is masked out.
  auto old_lp = torch::zeros({4});
  auto new_lp = torch::tensor({0.5f, -0.5f, 0.1f, 5.0f});
  auto adv = torch::tensor({1.0f, -2.0f, 3.0f, 100.0f});
  auto mask = torch::tensor({1.0f, 1.0f, 1.0f, 0.0f});
  auto t = clipped_policy_loss(new_lp, old_lp, adv, mask, 0.2);
  const double s0 = std::min(std::exp(0.5) * 1.0, 1.2 * 1.0);
  const double s1 = std::min(std::exp(-0.5) * -2.0, 0.8 * -2.0);
  const double s2 = std::min(std::exp(0.1) * 3.0, std::exp(0.1) * 3.0);
  EXPECT_NEAR(t.loss.item<double>(), -(s0 + s1 + s2) / 3.0, 1e-5);
  EXPECT_NEAR(t.clip_fraction.item<double>(), 2.0 / 3.0, 1e-6);
  const double kl = ((std::exp(0.5) - 1 - 0.5) + (std::exp(-0.5) - 1 + 0.5) +
                     (std::exp(0.1) - 1 - 0.1)) / 3.0;
  EXPECT_NEAR(t.approx_kl.item<double>(), kl, 1e-5);
}

TEST(PolicyLoss, GradientVanishesWhereClipped) {
  auto new_lp = torch::tensor({0.5f, 0.0f}).set_requires_grad(true);
  auto t = clipped_policy_loss(new_lp, torch::zeros({2}), torch::tensor({1.0f, 1.0f}),
                               torch::ones({2}), 0.2);
  t.loss.backward();
  EXPECT_EQ(new_lp.grad()[0].item<float>(), 0.0f);             // ratio 1.65 > 1.2 with A > 0
  EXPECT_NEAR(new_lp.grad()[1].item<float>(), -0.5f, 1e-6);    // d/dlp of -ratio*A/2 at ratio 1
}

TEST(ValueLoss, ClippedHandValues) {
  auto v = torch::tensor({1.0f, 0.0f, 2.0f});
  auto old_v = torch::tensor({0.0f, 0.0f, 1.9f});
  auto ret = torch::tensor({0.0f, 1.0f, 2.0f});
  auto mask = torch::ones({3});
  // sample 0: unclipped (1-0)^2 = 1, clipped (0.2 - 0)^2 = .04 -> max 1
  // sample 1: both (0 - 1)^2 = 1; sample 2: (2-2)^2 = 0, clipped (2.0-2)^2 = 0 (delta .1 < .2)
  EXPECT_NEAR(clipped_value_loss(v, old_v, ret, mask, 0.2).item<double>(), 0.5 * (1 + 1 + 0) / 3,
              1e-6);
  // Moving far away from old value toward the target is limited: v = 3, old 0, R = 3.
  auto l = clipped_value_loss(torch::tensor({3.0f}), torch::tensor({0.0f}),
                              torch::tensor({3.0f}), torch::ones({1}), 0.2);
  EXPECT_NEAR(l.item<double>(), 0.5 * (3 - 0.2) * (3 - 0.2), 1e-5);
}

TEST(ValueNormalizer, MatchesBatchStatisticsAcrossUpdates) {
  std::mt19937 rng(7);
  std::normal_distribution<float> n(3.0f, 2.0f);
  std::vector<float> all;
  ValueNormalizer norm;
  for (int b = 0; b < 5; ++b) {
    std::vector<float> x(100 + 37 * b), m(x.size(), 1.0f);
    for (std::size_t i = 0; i < x.size(); ++i) {
      x[i] = n(rng);
      if (i % 7 == 0) m[i] = 0.0f;
      if (m[i] > 0) all.push_back(x[i]);
    }
    norm.update(x.data(), m.data(), static_cast<std::int64_t>(x.size()));
  }
  double mean = 0;
  for (float x : all) mean += x;
  mean /= all.size();
  double var = 0;
  for (float x : all) var += (x - mean) * (x - mean);
  var /= all.size();
  EXPECT_EQ(norm.count(), static_cast<double>(all.size()));
  EXPECT_NEAR(norm.mean(), mean, 1e-9);
  EXPECT_NEAR(norm.variance(), var, 1e-9);
  EXPECT_NEAR(norm.denormalize(norm.normalize(1.234f)), 1.234f, 1e-5);
  EXPECT_NEAR(norm.normalize(static_cast<float>(mean)), 0.0f, 1e-5);
}

TEST(NormalizeMasked, ZeroMeanUnitVarianceOnLiveEntries) {
  auto x = torch::tensor({1.0f, 2.0f, 3.0f, 100.0f});
  auto m = torch::tensor({1.0f, 1.0f, 1.0f, 0.0f});
  auto y = normalize_masked(x, m);
  EXPECT_NEAR(masked_mean(y, m).item<double>(), 0.0, 1e-6);
  EXPECT_NEAR(masked_mean(y.pow(2), m).item<double>(), 1.0, 1e-5);
  EXPECT_EQ(y[3].item<float>(), 0.0f);
}

TEST(MinibatchSchedule, EvenBatchesOverAPermutationWithoutARemainder) {
  // The quick setting: 8 worlds x 128 steps, minibatch 1024 samples / N = 3 -> 341 world steps.
  // The earlier cut gave 341, 341, 341, 1; now 342, 341, 341.
  std::mt19937_64 rng(7);
  const auto batches = minibatch_schedule(1024, 341, rng);
  ASSERT_EQ(batches.size(), 3u);
  EXPECT_EQ(batches[0].size(), 342u);
  EXPECT_EQ(batches[1].size(), 341u);
  EXPECT_EQ(batches[2].size(), 341u);
  std::vector<std::int64_t> all;
  for (const auto& b : batches) all.insert(all.end(), b.begin(), b.end());
  std::vector<std::int64_t> sorted = all;
  std::sort(sorted.begin(), sorted.end());
  for (std::int64_t i = 0; i < 1024; ++i) ASSERT_EQ(sorted[static_cast<std::size_t>(i)], i);
  EXPECT_FALSE(std::is_sorted(all.begin(), all.end()));  // shuffled
  // Same generator state, same schedule; the permutation is std::shuffle's of 0..n-1.
  std::mt19937_64 a(3), b(3);
  EXPECT_EQ(minibatch_schedule(100, 30, a), minibatch_schedule(100, 30, b));
  for (auto [units, target] : {std::pair{5, 64}, {64, 64}, {100, 30}, {7, 2}, {1, 1}}) {
    std::mt19937_64 g(1);
    const auto s = minibatch_schedule(units, target, g);
    std::size_t lo = 1u << 30, hi = 0, total = 0;
    for (const auto& batch : s) {
      lo = std::min(lo, batch.size());
      hi = std::max(hi, batch.size());
      total += batch.size();
    }
    EXPECT_EQ(total, static_cast<std::size_t>(units)) << units << "/" << target;
    EXPECT_LE(hi - lo, 1u) << units << "/" << target;
    EXPECT_GE(lo, 1u) << units << "/" << target;
  }
}

TEST(ExplainedVariance, HandValuesAndTheMask) {
  const std::vector<float> ret = {1, 2, 3, 4, 100};
  const std::vector<float> perfect = {1, 2, 3, 4, -5};
  const std::vector<float> mean = {2.5f, 2.5f, 2.5f, 2.5f, 0};
  const std::vector<float> off = {2, 2, 4, 4, 0};  // residuals -1, 0, -1, 0: Var 0.25 of Var 1.25
  const std::vector<float> mask = {1, 1, 1, 1, 0};
  EXPECT_NEAR(explained_variance(perfect.data(), ret.data(), mask.data(), 5), 1.0, 1e-12);
  EXPECT_NEAR(explained_variance(mean.data(), ret.data(), mask.data(), 5), 0.0, 1e-12);
  EXPECT_NEAR(explained_variance(off.data(), ret.data(), mask.data(), 5), 1.0 - 0.25 / 1.25, 1e-9);
  const std::vector<float> none = {0, 0, 0, 0, 0};
  EXPECT_TRUE(std::isnan(explained_variance(off.data(), ret.data(), none.data(), 5)));
}

}  // namespace
}  // namespace fmea::policy
