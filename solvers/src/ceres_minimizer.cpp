// Ceres backend: GradientProblem + quasi-Newton line search on per-row softmax logits. Ceres 2.1
// has no simplex manifold; logits keep each row exactly on the simplex and need none.
#include "minimizer.hpp"

#include <ceres/first_order_function.h>
#include <ceres/gradient_problem.h>
#include <ceres/gradient_problem_solver.h>
#include <glog/logging.h>

#include <algorithm>
#include <map>
#include <memory>

namespace fmea::solvers::internal {
namespace {

// A FirstOrderFunction of fixed size that forwards to the current LogitFunction, so that one
// GradientProblem per size serves every block and every call.
class Forwarder final : public ceres::FirstOrderFunction {
 public:
  explicit Forwarder(int n) : n_(n) {}
  bool Evaluate(const double* x, double* cost, double* gradient) const override {
    return target_->evaluate(x, cost, gradient);
  }
  int NumParameters() const override { return n_; }
  void set_target(const LogitFunction* target) { target_ = target; }

 private:
  int n_;
  const LogitFunction* target_ = nullptr;
};

// Dense BFGS up to this many parameters, LBFGS above. On coupled blocks (cause beliefs, noise)
// LBFGS with rank 20 crawled (500 iterations without converging where BFGS needs about 200);
// dense BFGS costs O(n^2) per iteration, negligible against an evaluation at these sizes.
constexpr int kMaxDenseBfgsParameters = 200;

// Near convergence Ceres' line search can meet a constant interpolating polynomial and logs a
// warning through glog. When the host has not set up glog, such lines would go straight to
// stderr; they carry no information for a caller (the result is checked by its KKT residual), so
// they are held back for the duration of a solve.
class QuietGlog {
 public:
  QuietGlog() : saved_(FLAGS_minloglevel), active_(!google::IsGoogleLoggingInitialized()) {
    if (active_) FLAGS_minloglevel = std::max(saved_, static_cast<int>(google::GLOG_ERROR));
  }
  ~QuietGlog() {
    if (active_) FLAGS_minloglevel = saved_;
  }
  QuietGlog(const QuietGlog&) = delete;
  QuietGlog& operator=(const QuietGlog&) = delete;

 private:
  int saved_;
  bool active_;
};

class CeresMinimizer final : public Minimizer {
 public:
  explicit CeresMinimizer(const CalibrationOptions& options) {
    options_.line_search_type = ceres::WOLFE;
    options_.use_approximate_eigenvalue_bfgs_scaling = true;
    options_.max_num_iterations = options.max_iterations;
    options_.gradient_tolerance = options.gradient_tolerance;
    options_.function_tolerance = options.function_tolerance;
    options_.parameter_tolerance = 1e-14;
    options_.logging_type = ceres::SILENT;
    options_.minimizer_progress_to_stdout = false;
  }

  std::string name() const override { return "ceres"; }

  MinimizeResult minimize(const BlockFunction& f, double* w) override {
    const int n = f.num_entries();
    Cached& cached = problems_[n];
    if (!cached.problem) {
      cached.forwarder = new Forwarder(n);
      cached.problem = std::make_unique<ceres::GradientProblem>(cached.forwarder);  // owns it
    }
    LogitFunction logits(f);
    cached.forwarder->set_target(&logits);
    x_.resize(n);
    logits.to_logits(w, x_.data());
    ceres::GradientProblemSolver::Summary summary;
    options_.line_search_direction_type = n <= kMaxDenseBfgsParameters ? ceres::BFGS : ceres::LBFGS;
    {
      const QuietGlog quiet;
      ceres::Solve(options_, *cached.problem, x_.data(), &summary);
    }
    cached.forwarder->set_target(nullptr);
    logits.to_entries(x_.data(), w);

    MinimizeResult r;
    r.success = summary.termination_type == ceres::CONVERGENCE;
    r.message = summary.message;
    r.iterations = static_cast<int>(summary.iterations.size()) - 1;
    r.evaluations = summary.num_cost_evaluations + summary.num_gradient_evaluations;
    return r;
  }

 private:
  struct Cached {
    Forwarder* forwarder = nullptr;  // owned by problem
    std::unique_ptr<ceres::GradientProblem> problem;
  };
  ceres::GradientProblemSolver::Options options_;
  std::map<int, Cached> problems_;
  std::vector<double> x_;
};

}  // namespace

std::unique_ptr<Minimizer> make_ceres_minimizer(const CalibrationOptions& options) {
  return std::make_unique<CeresMinimizer>(options);
}

}  // namespace fmea::solvers::internal
