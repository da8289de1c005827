#include "fmea/policy/trust_region.hpp"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cmath>
#include <functional>
#include <memory>
#include <ostream>
#include <tuple>
#include <vector>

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

TEST(CategoricalKl, IsTheMaskedMeanOfHandComputedRowKls) {
  // Three rows of two actions; the mask keeps rows 0 and 2. Each row's KL(old || new) by hand:
  // row 0: old (0.5, 0.5), new softmax(0, log 3) = (0.25, 0.75)
  //        KL = 0.5 log(0.5 / 0.25) + 0.5 log(0.5 / 0.75)
  // row 1: masked out, and far apart, so a mask that is ignored changes the mean
  // row 2: old softmax(log 4, 0) = (0.8, 0.2), new (0.5, 0.5)
  //        KL = 0.8 log(0.8 / 0.5) + 0.2 log(0.2 / 0.5)
  const auto old_logits =
      torch::tensor({0.0, 0.0, 0.0, 10.0, std::log(4.0), 0.0}, torch::kFloat64).view({3, 2});
  const auto new_logits =
      torch::tensor({0.0, std::log(3.0), 10.0, 0.0, 0.0, 0.0}, torch::kFloat64).view({3, 2});
  const auto mask = torch::tensor({1.0, 0.0, 1.0}, torch::kFloat64);
  const double kl0 = 0.5 * std::log(0.5 / 0.25) + 0.5 * std::log(0.5 / 0.75);
  const double kl2 = 0.8 * std::log(0.8 / 0.5) + 0.2 * std::log(0.2 / 0.5);
  EXPECT_NEAR(categorical_kl(old_logits, new_logits, mask).item<double>(), (kl0 + kl2) / 2, 1e-12);
  // All rows: row 1's KL (about 10 nats) enters the mean.
  // Row 1: old = (q, p), new = (p, q) with p = 1 / (1 + e^-10), q = 1 - p, so
  // KL = q log(q / p) + p log(p / q) = (p - q) * 10.
  const double p = 1 / (1 + std::exp(-10.0)), q = 1 - p;
  const double kl1 = (p - q) * 10.0;
  EXPECT_NEAR(categorical_kl(old_logits, new_logits, torch::ones({3}, torch::kFloat64))
                  .item<double>(),
              (kl0 + kl1 + kl2) / 3, 1e-9);
  // No live row: 0, not NaN.
  EXPECT_EQ(categorical_kl(old_logits, new_logits, torch::zeros({3}, torch::kFloat64))
                .item<double>(),
            0.0);
  // The gradient reaches only the new logits of live rows.
  auto live = new_logits.clone().requires_grad_(true);
  categorical_kl(old_logits, live, mask).backward();
  EXPECT_EQ(live.grad()[1].abs().sum().item<double>(), 0.0);
  EXPECT_GT(live.grad()[0].abs().sum().item<double>(), 0.0);
  EXPECT_GT(live.grad()[2].abs().sum().item<double>(), 0.0);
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

// A categorical policy logits = W x + b on a fixed batch, its old policy, sampled actions and
// advantages: everything cpo_line_search needs, with the surrogates as in the trainer.
class LineSearchProblem {
 public:
  static constexpr int kActions = 5;

  LineSearchProblem(int inputs, int batch, std::uint64_t seed) {
    torch::manual_seed(seed);
    lin_ = torch::nn::Linear(inputs, kActions);
    lin_->to(torch::kFloat64);
    x_ = torch::randn({batch, inputs}, torch::kFloat64);
    old_logits_ = lin_->forward(x_).detach();
    actions_ = torch::multinomial(torch::softmax(old_logits_, -1), 1);
    old_lp_ = torch::log_softmax(old_logits_, -1).gather(1, actions_).squeeze(1);
    adv_ = torch::randn({batch}, torch::kFloat64);
    cost_adv_ = torch::randn({batch}, torch::kFloat64);
    mask_ = torch::ones({batch}, torch::kFloat64);
  }
  std::vector<torch::Tensor> params() const { return {lin_->weight, lin_->bias}; }
  std::vector<torch::Tensor> snapshot() const {
    return {lin_->weight.detach().clone(), lin_->bias.detach().clone()};
  }
  bool bit_identical(const std::vector<torch::Tensor>& snap) const {
    return torch::equal(lin_->weight, snap[0]) && torch::equal(lin_->bias, snap[1]);
  }
  // Reward surrogate, cost surrogate, KL; differentiable unless wrapped in NoGradGuard.
  std::tuple<torch::Tensor, torch::Tensor, torch::Tensor> surrogates() {
    const auto logits = lin_->forward(x_);
    const auto ratio =
        (torch::log_softmax(logits, -1).gather(1, actions_).squeeze(1) - old_lp_).exp();
    return {(ratio * adv_).mean(), (ratio * cost_adv_).mean(),
            categorical_kl(old_logits_, logits, mask_)};
  }
  Surrogates evaluate() {
    torch::NoGradGuard no_grad;
    const auto [r, c, kl] = surrogates();
    return {r.item<double>(), c.item<double>(), kl.item<double>()};
  }
  std::function<Surrogates()> evaluator() {
    return [this] { return evaluate(); };
  }
  // Surrogates at theta0 + step, parameters given back afterwards.
  Surrogates evaluate_at(const torch::Tensor& step) {
    const auto start = flatten_parameters(params());
    assign_flat_parameters(params(), start + step);
    const Surrogates s = evaluate();
    assign_flat_parameters(params(), start);
    return s;
  }
  // Flat gradients of the reward and cost surrogates, and H^-1 of both by conjugate gradient.
  struct Directions {
    torch::Tensor g, b, v, w;
  };
  Directions directions(double damping) {
    const auto [reward, cost, kl] = surrogates();
    Directions d;
    d.g = -flat_gradient(reward, params()).detach();
    d.b = flat_gradient(cost, params()).detach();
    const auto kl_grad = flat_gradient(kl, params(), /*create_graph=*/true);
    auto fvp = [&](const torch::Tensor& v) {
      return fisher_vector_product(kl_grad, params(), v, damping);
    };
    d.v = conjugate_gradient(fvp, d.g, 20);
    d.w = conjugate_gradient(fvp, d.b, 20);
    return d;
  }

 private:
  torch::nn::Linear lin_{nullptr};
  torch::Tensor x_, old_logits_, actions_, old_lp_, adv_, cost_adv_, mask_;
};

struct ProblemShape {
  int inputs, batch;
  std::uint64_t seed;
};
void PrintTo(const ProblemShape& p, std::ostream* os) {
  *os << p.inputs << " inputs, batch " << p.batch << ", seed " << p.seed;
}

// Each test: the problem of its shape, the surrogates before any step and a copy of the
// parameters.
class CpoLineSearchTest : public ::testing::TestWithParam<ProblemShape> {
 protected:
  void SetUp() override {
    const auto [inputs, batch, seed] = GetParam();
    problem_ = std::make_unique<LineSearchProblem>(inputs, batch, seed);
    before = p().evaluate();
    snap = p().snapshot();
  }
  LineSearchProblem& p() { return *problem_; }
  // `step` halved until the KL at theta0 + step is at most `max_kl` (at most 60 times).
  torch::Tensor shrink_until(torch::Tensor step, double max_kl) {
    for (int i = 0; i < 60 && p().evaluate_at(step).kl > max_kl; ++i) step = step * 0.5;
    return step;
  }

  Surrogates before;
  std::vector<torch::Tensor> snap;

 private:
  std::unique_ptr<LineSearchProblem> problem_;
};

TEST_P(CpoLineSearchTest, RestoresTheOldParametersWhenNoStepFitsTheTrustRegion) {
  auto& p = this->p();
  const auto step = 1e3 * torch::randn({flatten_parameters(p.params()).numel()}, torch::kFloat64);
  const double delta = 0.01, fraction = 0.5;
  const int steps = 4;
  // Even the smallest candidate leaves the trust region.
  ASSERT_GT(p.evaluate_at(std::pow(fraction, steps - 1) * step).kl, delta);
  const auto result = cpo_line_search(p.params(), step, CpoCase::kUnconstrained, -1.0, before,
                                      delta, steps, fraction, p.evaluator());
  EXPECT_FALSE(result.accepted);
  EXPECT_EQ(result.tries, steps);
  EXPECT_EQ(result.fraction, 0.0);
  EXPECT_TRUE(p.bit_identical(snap));
  EXPECT_EQ(result.at.reward, before.reward);
  EXPECT_EQ(p.evaluate().reward, before.reward);
}

TEST_P(CpoLineSearchTest, RestoresTheOldParametersWhenEveryStepRaisesTheCost) {
  auto& p = this->p();
  const auto d = p.directions(0.1);
  // Infeasible (c > 0): a candidate must not raise the cost surrogate. Step up the cost gradient,
  // small enough that every candidate is well inside the trust region.
  const double delta = 0.01, c = 0.05;
  const auto step = shrink_until(d.w, delta / 4);
  ASSERT_LE(p.evaluate_at(step).kl, delta / 4);
  ASSERT_GT(p.evaluate_at(step).cost, before.cost);
  ASSERT_GT(p.evaluate_at(std::pow(0.5, 9) * step).cost, before.cost);
  const auto result = cpo_line_search(p.params(), step, CpoCase::kRecoverable, c, before, delta, 10,
                                      0.5, p.evaluator());
  EXPECT_FALSE(result.accepted);
  EXPECT_EQ(result.tries, 10);
  EXPECT_TRUE(p.bit_identical(snap));
}

TEST_P(CpoLineSearchTest, RestoresTheOldParametersWhenEveryStepLowersTheReward) {
  auto& p = this->p();
  const auto d = p.directions(0.1);
  // Feasible with all the cost slack one wants, but the step goes down the reward: rejected.
  // v = H^-1 g, g the gradient of minus the reward surrogate: the reward falls.
  const auto step = shrink_until(d.v, 0.0025);
  ASSERT_LT(p.evaluate_at(step).reward, before.reward);
  const auto result = cpo_line_search(p.params(), step, CpoCase::kWholeRegionFeasible, -100.0,
                                      before, 0.01, 10, 0.5, p.evaluator());
  EXPECT_FALSE(result.accepted);
  EXPECT_TRUE(p.bit_identical(snap));
  // The same step while recovering (no improvement asked, cost slack 100) is accepted at once.
  const auto recovery = cpo_line_search(p.params(), step, CpoCase::kInfeasible, -100.0, before,
                                        0.01, 10, 0.5, p.evaluator());
  EXPECT_TRUE(recovery.accepted);
  EXPECT_EQ(recovery.fraction, 1.0);
  EXPECT_FALSE(p.bit_identical(snap));
}

TEST_P(CpoLineSearchTest, AcceptsTheCpoStepInsideTheTrustRegion) {
  auto& p = this->p();
  const auto d = p.directions(0.1);
  const double delta = 0.01;
  for (double c : {-0.5, -0.01, 0.01}) {
    const double q = d.g.dot(d.v).item<double>(), r = d.g.dot(d.w).item<double>(),
                 s = d.b.dot(d.w).item<double>();
    const auto dual = solve_cpo_dual(q, r, s, c, delta, false);
    const auto step = cpo_step(dual, d.v, d.w, s, delta);
    const auto result =
        cpo_line_search(p.params(), step, dual.which, c, before, delta, 10, 0.5, p.evaluator());
    ASSERT_TRUE(result.accepted) << "c = " << c << ", case " << to_string(dual.which);
    EXPECT_FALSE(p.bit_identical(snap));
    // What is left in place is the candidate that was accepted, and it meets every condition.
    const auto now = p.evaluate();
    EXPECT_EQ(now.kl, result.at.kl);
    EXPECT_LE(now.kl, delta);
    EXPECT_GT(now.kl, 0.0);
    EXPECT_LE(now.cost - before.cost, std::max(-c, 0.0));
    if (dual.which != CpoCase::kRecoverable && dual.which != CpoCase::kInfeasible) {
      EXPECT_GT(now.reward, before.reward);
    }
    // The first candidate that passed: the one twice as long (if tried) did not.
    EXPECT_EQ(result.fraction, std::pow(0.5, result.tries - 1));
    assign_flat_parameters(p.params(), flatten_parameters(snap));
    ASSERT_TRUE(p.bit_identical(snap));
  }
}

TEST_P(CpoLineSearchTest, KeepsTheFirstCandidateInsideTheTrustRegion) {
  auto& p = this->p();
  const auto d = p.directions(0.1);
  // Sixteen times the TRPO step: the first candidates are far outside the region.
  const double delta = 0.01, q = d.g.dot(d.v).item<double>();
  const auto step = -16.0 * std::sqrt(2.0 * delta / q) * d.v;
  const auto result = cpo_line_search(p.params(), step, CpoCase::kUnconstrained, -1.0, before,
                                      delta, 10, 0.5, p.evaluator());
  ASSERT_TRUE(result.accepted);
  EXPECT_GT(result.tries, 1);
  EXPECT_EQ(result.fraction, std::pow(0.5, result.tries - 1));
  EXPECT_LE(result.at.kl, delta);
  // The candidate before it (twice as long) failed a condition.
  assign_flat_parameters(p.params(), flatten_parameters(snap));
  const auto longer = p.evaluate_at(2.0 * result.fraction * step);
  EXPECT_TRUE(longer.kl > delta || !(longer.reward > before.reward)) << "skipped a candidate";
}

TEST(CpoLineSearch, AZeroStepIsNotAnAcceptance) {
  LineSearchProblem p(3, 16, 7);
  const auto snap = p.snapshot();
  const auto zero = torch::zeros({flatten_parameters(p.params()).numel()}, torch::kFloat64);
  const auto result = cpo_line_search(p.params(), zero, CpoCase::kInfeasible, 1.0, p.evaluate(),
                                      0.01, 10, 0.5, p.evaluator());
  EXPECT_FALSE(result.accepted);
  EXPECT_EQ(result.tries, 0);
  EXPECT_TRUE(p.bit_identical(snap));
}

INSTANTIATE_TEST_SUITE_P(Shapes, CpoLineSearchTest,
                         ::testing::Values(ProblemShape{3, 16, 1}, ProblemShape{8, 64, 2},
                                           ProblemShape{20, 256, 3}));

}  // namespace
}  // namespace fmea::policy
