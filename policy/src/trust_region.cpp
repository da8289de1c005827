#include "fmea/policy/trust_region.hpp"

#include "fmea/policy/networks.hpp"

#include <torch/torch.h>

#include <algorithm>
#include <cmath>
#include <limits>

namespace fmea::policy {
namespace {

constexpr double kEps = 1e-8;

}  // namespace

torch::Tensor conjugate_gradient(const std::function<torch::Tensor(const torch::Tensor&)>& avp,
                                 const torch::Tensor& b, int iterations, double tol) {
  auto x = torch::zeros_like(b);
  auto r = b.clone();
  auto p = b.clone();
  double rr = r.dot(r).item<double>();
  for (int i = 0; i < iterations && rr >= tol; ++i) {
    const auto ap = avp(p);
    const double pap = p.dot(ap).item<double>();
    if (!(pap > 0.0)) break;  // not positive definite along p (or exhausted): keep x
    const double alpha = rr / pap;
    x = x + alpha * p;
    r = r - alpha * ap;
    const double rr_new = r.dot(r).item<double>();
    p = r + (rr_new / rr) * p;
    rr = rr_new;
  }
  return x;
}

torch::Tensor categorical_kl(const torch::Tensor& old_logits, const torch::Tensor& new_logits,
                             const torch::Tensor& mask) {
  const auto old_lp = log_softmax_last(old_logits.detach());
  const auto new_lp = log_softmax_last(new_logits);
  const auto kl = (old_lp.exp() * (old_lp - new_lp)).sum(-1);
  return (kl * mask).sum() / mask.sum().clamp_min(1.0);
}

torch::Tensor flatten_parameters(const std::vector<torch::Tensor>& params) {
  std::vector<torch::Tensor> flat;
  for (const auto& p : params) flat.push_back(p.detach().reshape({-1}));
  return torch::cat(flat);
}

void assign_flat_parameters(const std::vector<torch::Tensor>& params, const torch::Tensor& flat) {
  torch::NoGradGuard no_grad;
  int64_t offset = 0;
  for (const auto& p : params) {
    const auto n = p.numel();
    p.copy_(flat.narrow(0, offset, n).view_as(p));
    offset += n;
  }
}

torch::Tensor flat_gradient(const torch::Tensor& scalar, const std::vector<torch::Tensor>& params,
                            bool create_graph) {
  const auto grads = torch::autograd::grad({scalar}, params, {}, /*retain_graph=*/true,
                                           create_graph, /*allow_unused=*/true);
  std::vector<torch::Tensor> flat;
  for (std::size_t i = 0; i < params.size(); ++i) {
    flat.push_back(grads[i].defined() ? grads[i].reshape({-1})
                                      : torch::zeros({params[i].numel()}, params[i].options()));
  }
  return torch::cat(flat);
}

torch::Tensor fisher_vector_product(const torch::Tensor& kl_gradient_flat,
                                    const std::vector<torch::Tensor>& params,
                                    const torch::Tensor& v, double damping) {
  const auto gv = (kl_gradient_flat * v.detach()).sum();
  return flat_gradient(gv, params, false).detach() + damping * v;
}

std::string_view to_string(CpoCase c) {
  switch (c) {
    case CpoCase::kInfeasible:
      return "infeasible";
    case CpoCase::kRecoverable:
      return "recoverable";
    case CpoCase::kMostlyFeasible:
      return "mostly-feasible";
    case CpoCase::kWholeRegionFeasible:
      return "whole-region-feasible";
    case CpoCase::kUnconstrained:
      return "unconstrained";
  }
  return "?";
}

CpoDual solve_cpo_dual(double q, double r, double s, double c, double delta,
                       bool cost_gradient_zero) {
  CpoDual d;
  if (cost_gradient_zero || !(s > kEps)) {
    // No usable cost direction: a TRPO step if feasible, nothing to recover with otherwise.
    d.which = c < 0 ? CpoCase::kUnconstrained : CpoCase::kInfeasible;
    d.lambda = std::sqrt(q / (2.0 * delta));
    return d;
  }
  const double a = q - r * r / s;          // >= 0 by Cauchy-Schwarz
  const double b = 2.0 * delta - c * c / s;  // > 0: the constraint plane cuts the trust region
  if (c < 0 && b < 0) {
    d.which = CpoCase::kWholeRegionFeasible;
    d.lambda = std::sqrt(q / (2.0 * delta));
    return d;
  }
  if (b < 0) {  // c >= 0: no feasible point in the region
    d.which = CpoCase::kInfeasible;
    d.nu = std::sqrt(2.0 * delta / s);
    return d;
  }
  d.which = c < 0 ? CpoCase::kMostlyFeasible : CpoCase::kRecoverable;
  // Dual over lambda: nu = max(0, lambda c - r) / s splits the half-line at r / c. Where nu > 0
  // the dual is f_a = -(a / lambda + b lambda) / 2 - r c / s, elsewhere f_b = -(q / lambda +
  // 2 delta lambda) / 2; maximize each on its interval and keep the better.
  // An empty interval takes no part (value -inf). |c| ~ 0 splits at +inf for r > 0 (nu = 0
  // everywhere: f_b) and at 0 otherwise (nu > 0 for every lambda: f_a).
  const double inf = std::numeric_limits<double>::infinity();
  const bool c_zero = std::abs(c) <= kEps;
  const double split = c_zero ? (r > 0 ? inf : 0.0) : r / c;
  double a_lo, a_hi, b_lo, b_hi;
  if (c < 0 && !c_zero) {
    a_lo = 0.0, a_hi = std::max(0.0, split), b_lo = std::max(0.0, split), b_hi = inf;
  } else {
    a_lo = std::max(0.0, split), a_hi = inf, b_lo = 0.0, b_hi = std::max(0.0, split);
  }
  auto clamp = [](double x, double lo, double hi) { return std::max(lo, std::min(hi, x)); };
  auto f_a = [&](double l) { return -0.5 * (a / (l + kEps) + b * l) - r * c / s; };
  auto f_b = [&](double l) { return -0.5 * (q / (l + kEps) + 2.0 * delta * l); };
  const bool a_empty = !(a_hi > a_lo), b_empty = !(b_hi > b_lo);
  const double lam_a = clamp(std::sqrt(std::max(a, 0.0) / std::max(b, kEps)), a_lo, a_hi);
  const double lam_b = clamp(std::sqrt(q / (2.0 * delta)), b_lo, b_hi);
  const double va = a_empty ? -inf : f_a(lam_a), vb = b_empty ? -inf : f_b(lam_b);
  d.lambda = va >= vb ? lam_a : lam_b;
  d.nu = std::max(0.0, d.lambda * c - r) / s;
  return d;
}

torch::Tensor cpo_step(const CpoDual& dual, const torch::Tensor& v, const torch::Tensor& w,
                       double s, double delta) {
  if (dual.which == CpoCase::kInfeasible) {
    if (!(s > kEps)) return torch::zeros_like(v);
    return -std::sqrt(2.0 * delta / s) * w;
  }
  return -(v + dual.nu * w) / (dual.lambda + kEps);
}

LineSearchResult cpo_line_search(const std::vector<torch::Tensor>& params,
                                 const torch::Tensor& step, CpoCase which, double c,
                                 const Surrogates& before, double delta, int steps, double fraction,
                                 const std::function<Surrogates()>& evaluate) {
  LineSearchResult result;
  result.at = before;
  if (step.abs().max().item<double>() == 0.0) return result;
  const bool need_improvement = which == CpoCase::kMostlyFeasible ||
                                which == CpoCase::kWholeRegionFeasible ||
                                which == CpoCase::kUnconstrained;
  const double cost_slack = std::max(-c, 0.0);
  const auto start = flatten_parameters(params);
  double f = 1.0;
  for (int j = 0; j < steps; ++j, f *= fraction) {
    assign_flat_parameters(params, start + f * step);
    const Surrogates now = evaluate();
    ++result.tries;
    if (std::isfinite(now.kl) && now.kl <= delta &&
        (!need_improvement || now.reward > before.reward) && now.cost - before.cost <= cost_slack) {
      result.accepted = true;
      result.fraction = f;
      result.at = now;
      return result;
    }
  }
  assign_flat_parameters(params, start);
  return result;
}

}  // namespace fmea::policy
