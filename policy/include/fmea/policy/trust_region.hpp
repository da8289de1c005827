// Trust-region machinery of MACPO (Gu et al., "Safe multi-agent reinforcement learning for
// multi-robot control", the paper's reference [14]) for categorical policies.
//
// The linearized constrained step at the current parameters theta (CPO, Achiam et al. 2017):
//   minimize   g^T x                  (g = gradient of the policy loss = -reward surrogate)
//   subject to b^T x + c <= 0          (b = gradient of the cost surrogate, c = J_c - limit)
//              1/2 x^T H x <= delta    (H = Fisher matrix of the policy, delta = kl_threshold)
// With v = H^-1 g, w = H^-1 b, q = g^T v, r = g^T w, s = b^T w, its solution is
//   x = -(v + nu w) / lambda
// where (lambda, nu) solve the dual; solve_cpo_dual() returns them with the case that applies:
//   kUnconstrained   the cost gradient is zero and the point feasible: plain TRPO step
//   kWholeRegionFeasible  c < 0 and the constraint plane misses the trust region: TRPO step
//   kMostlyFeasible  c < 0 and the plane cuts the region: constrained step
//   kRecoverable     c >= 0 but part of the region is feasible: constrained step
//   kInfeasible      no feasible point in the region: pure recovery x = -sqrt(2 delta / s) w
#pragma once

#include <torch/types.h>

#include <functional>
#include <string_view>
#include <vector>

namespace fmea::policy {

// Solves A x = b for a symmetric positive definite A given as a product `avp(v) = A v`, with at
// most `iterations` conjugate-gradient steps (stops early when the residual norm^2 < tol).
torch::Tensor conjugate_gradient(const std::function<torch::Tensor(const torch::Tensor&)>& avp,
                                 const torch::Tensor& b, int iterations, double tol = 1e-10);

// Mean over the masked rows of KL(softmax(old_logits) || softmax(new_logits)); old_logits are
// treated as constants. logits [B, A], mask [B].
torch::Tensor categorical_kl(const torch::Tensor& old_logits, const torch::Tensor& new_logits,
                             const torch::Tensor& mask);

// Parameters flattened to one vector, and back.
torch::Tensor flatten_parameters(const std::vector<torch::Tensor>& params);
void assign_flat_parameters(const std::vector<torch::Tensor>& params, const torch::Tensor& flat);
// Gradient of a scalar with respect to params, flattened (zeros for unused parameters).
torch::Tensor flat_gradient(const torch::Tensor& scalar, const std::vector<torch::Tensor>& params,
                            bool create_graph = false);

// Fisher-vector product F v + damping v, with F the Hessian at theta of the KL between the policy
// at theta (held fixed) and the policy at theta' (varied), computed by double backpropagation
// through `kl` (a scalar built from the current parameters with create_graph-able operations).
torch::Tensor fisher_vector_product(const torch::Tensor& kl_gradient_flat,
                                    const std::vector<torch::Tensor>& params,
                                    const torch::Tensor& v, double damping);

enum class CpoCase {
  kInfeasible = 0,
  kRecoverable = 1,
  kMostlyFeasible = 2,
  kWholeRegionFeasible = 3,
  kUnconstrained = 4,
};
std::string_view to_string(CpoCase c);

struct CpoDual {
  CpoCase which = CpoCase::kUnconstrained;
  double lambda = 0.0;  // multiplier of the trust region
  double nu = 0.0;      // multiplier of the cost constraint
};

// The dual solution for (q, r, s, c) and trust region delta. `cost_gradient_zero` is true when
// |b|^2 is negligible (then r and s are ignored).
CpoDual solve_cpo_dual(double q, double r, double s, double c, double delta,
                       bool cost_gradient_zero);

// The step x = -(v + nu w) / lambda, or the recovery step -sqrt(2 delta / s) w (kInfeasible).
torch::Tensor cpo_step(const CpoDual& dual, const torch::Tensor& v, const torch::Tensor& w,
                       double s, double delta);

// The surrogates of a policy at the parameters currently held: the reward surrogate (to be
// increased), the cost surrogate, and the KL from the policy that collected the data.
struct Surrogates {
  double reward = 0.0;
  double cost = 0.0;
  double kl = 0.0;
};

struct LineSearchResult {
  bool accepted = false;
  double fraction = 0.0;  // of the full step that was kept (0 when rejected)
  int tries = 0;          // candidate steps evaluated
  Surrogates at;          // at the parameters left in place (the old ones when rejected)
};

// CPO's backtracking line search. Tries theta0 + f * step for f = 1, fraction, fraction^2, ...
// (at most `steps` tries) and keeps the first candidate with
//   KL <= delta,
//   reward surrogate > before.reward, in the cases that step toward improvement (kUnconstrained,
//     kWholeRegionFeasible, kMostlyFeasible; not when recovering),
//   cost surrogate - before.cost <= max(-c, 0)    (c = J_c - limit),
// with a finite KL. Otherwise `params` are given back bit for bit. `evaluate` computes the
// surrogates at the values currently in `params`; `before` are its values at theta0. A zero step
// is never an acceptance (nothing is tried).
LineSearchResult cpo_line_search(const std::vector<torch::Tensor>& params,
                                 const torch::Tensor& step, CpoCase which, double c,
                                 const Surrogates& before, double delta, int steps, double fraction,
                                 const std::function<Surrogates()>& evaluate);

}  // namespace fmea::policy
