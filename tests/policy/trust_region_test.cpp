#include "fmea/policy/trust_region.hpp"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cmath>

namespace fmea::policy {
namespace {

TEST(ConjugateGradient, SolvesAKnownSpdSystem) {
  torch::manual_seed(0);
  const auto m = torch::randn({6, 6}, torch::kFloat64);
  const auto a = m.mm(m.t()) + 0.5 * torch::eye(6, torch::kFloat64);
  const auto x_true = torch::randn({6}, torch::kFloat64);
  const auto b = a.mv(x_true);
  const auto x = conjugate_gradient([&](const torch::Tensor& v) { return a.mv(v); }, b, 50, 1e-20);
  EXPECT_LT((x - x_true).abs().max().item<double>(), 1e-8);
  // Ten iterations on a 6x6 system are exact up to rounding too (n steps suffice in theory).
  const auto x10 = conjugate_gradient([&](const torch::Tensor& v) { return a.mv(v); }, b, 10);
  EXPECT_LT((x10 - x_true).abs().max().item<double>(), 1e-5);
}

TEST(FisherVectorProduct, EqualsTheKlHessianByAutograd) {
  torch::manual_seed(1);
  auto lin = torch::nn::Linear(3, 4);
  lin->to(torch::kFloat64);
  const std::vector<torch::Tensor> params = {lin->weight, lin->bias};
  const auto x = torch::randn({8, 3}, torch::kFloat64);
  const auto mask = torch::ones({8}, torch::kFloat64);
  const auto old_logits = lin->forward(x).detach();
  const auto kl = categorical_kl(old_logits, lin->forward(x), mask);
  EXPECT_NEAR(kl.item<double>(), 0.0, 1e-12);
  const auto g = flat_gradient(kl, params, /*create_graph=*/true);
  const auto n = g.numel();
  // Hessian of the KL at theta, column by column with autograd.
  auto hessian = torch::zeros({n, n}, torch::kFloat64);
  for (int64_t i = 0; i < n; ++i) hessian.select(1, i).copy_(flat_gradient(g[i], params));
  const auto v = torch::randn({n}, torch::kFloat64);
  const auto fvp = fisher_vector_product(g, params, v, 0.1);
  EXPECT_LT((fvp - (hessian.mv(v) + 0.1 * v)).abs().max().item<double>(), 1e-10);
  // The KL Hessian at theta is the Fisher matrix: symmetric positive semi-definite.
  EXPECT_LT((hessian - hessian.t()).abs().max().item<double>(), 1e-10);
  EXPECT_GT(torch::linalg::eigvalsh(hessian, "L").min().item<double>(), -1e-10);
}

TEST(FlatParameters, RoundTrip) {
  auto lin = torch::nn::Linear(2, 3);
  const std::vector<torch::Tensor> params = {lin->weight, lin->bias};
  const auto flat = flatten_parameters(params);
  EXPECT_EQ(flat.numel(), 9);
  assign_flat_parameters(params, flat * 2);
  EXPECT_TRUE(torch::allclose(flatten_parameters(params), flat * 2));
}

// Brute force: min g^T x over a fine polar grid of the 2-D trust region 1/2 |x|^2 <= delta
// intersected with b^T x + c <= 0 (H = I). Returns +inf if nothing is feasible.
double brute_force_min(const torch::Tensor& g, const torch::Tensor& b, double c, double delta) {
  double best = std::numeric_limits<double>::infinity();
  const double radius = std::sqrt(2 * delta);
  const double g0 = g[0].item<double>(), g1 = g[1].item<double>();
  const double b0 = b[0].item<double>(), b1 = b[1].item<double>();
  for (int i = 0; i <= 400; ++i) {
    for (int j = 0; j < 720; ++j) {
      const double rho = radius * i / 400.0, th = 2 * M_PI * j / 720.0;
      const double x0 = rho * std::cos(th), x1 = rho * std::sin(th);
      if (b0 * x0 + b1 * x1 + c > 0) continue;
      best = std::min(best, g0 * x0 + g1 * x1);
    }
  }
  return best;
}

struct DualCase {
  double g0, g1, b0, b1, c;
  CpoCase expected;
};

class CpoDualTest : public ::testing::TestWithParam<DualCase> {};

TEST_P(CpoDualTest, StepSolvesTheLinearizedProblem) {
  const auto p = GetParam();
  const double delta = 0.02;
  const auto g = torch::tensor({p.g0, p.g1}, torch::kFloat64);
  const auto b = torch::tensor({p.b0, p.b1}, torch::kFloat64);
  // H = I: v = g, w = b.
  const double q = g.dot(g).item<double>(), r = g.dot(b).item<double>(),
               s = b.dot(b).item<double>();
  const auto dual = solve_cpo_dual(q, r, s, p.c, delta, s < 1e-12);
  EXPECT_EQ(dual.which, p.expected) << to_string(dual.which);
  const auto x = cpo_step(dual, g, b, s, delta);
  const double kl = 0.5 * x.dot(x).item<double>();
  if (dual.which == CpoCase::kInfeasible) {
    // Recovery: the whole trust-region radius straight down the cost gradient.
    EXPECT_NEAR(kl, delta, 1e-9);
    EXPECT_LT((x + std::sqrt(2 * delta / s) * b).abs().max().item<double>(), 1e-12);
    EXPECT_EQ(brute_force_min(g, b, p.c, delta), std::numeric_limits<double>::infinity());
    return;
  }
  EXPECT_LE(kl, delta * (1 + 1e-6));
  EXPECT_LE(b.dot(x).item<double>() + p.c, 1e-6);
  const double value = g.dot(x).item<double>();
  const double best = brute_force_min(g, b, p.c, delta);
  EXPECT_LE(value, best + 1e-4) << "step is worse than a feasible grid point";
  EXPECT_GE(value, best - 2e-3) << "step beats the grid by more than its resolution";
}

INSTANTIATE_TEST_SUITE_P(
    Cases, CpoDualTest,
    ::testing::Values(
        // Cost gradient zero, feasible: TRPO.
        DualCase{1.0, 0.5, 0.0, 0.0, -0.1, CpoCase::kUnconstrained},
        // Feasible, the constraint plane far outside the trust region (c^2 / s > 2 delta).
        DualCase{1.0, 0.0, 0.0, 1.0, -0.5, CpoCase::kWholeRegionFeasible},
        // Feasible, the plane cuts the region and the TRPO step would cross it.
        DualCase{1.0, 0.2, -1.0, 0.0, -0.05, CpoCase::kMostlyFeasible},
        // Feasible, plane cuts the region but the TRPO step stays on the right side.
        DualCase{1.0, 0.0, 0.0, 1.0, -0.1, CpoCase::kMostlyFeasible},
        // Infeasible start, part of the region feasible.
        DualCase{0.3, -1.0, 1.0, 0.2, 0.05, CpoCase::kRecoverable},
        // Infeasible and no feasible point within the region: recovery.
        DualCase{1.0, 0.0, 1.0, 0.0, 0.5, CpoCase::kInfeasible}));

}  // namespace
}  // namespace fmea::policy
