// NLopt backend, through its C API (return codes instead of exceptions for normal stops):
// LBFGS on per-row softmax logits, or SLSQP on the entries with bounds and one equality
// constraint per row.
#include "minimizer.hpp"

#include <nlopt.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <memory>

namespace fmea::solvers::internal {
namespace {

// SLSQP keeps entries at least this far from 0, where the log terms are infinite.
constexpr double kSlsqpLowerBound = 1e-12;

struct OptDeleter {
  void operator()(nlopt_opt o) const { nlopt_destroy(o); }
};
using Opt = std::unique_ptr<std::remove_pointer_t<nlopt_opt>, OptDeleter>;

double logit_objective(unsigned /*n*/, const double* x, double* grad, void* data) {
  double value = 0.0;
  if (!static_cast<const LogitFunction*>(data)->evaluate(x, &value, grad)) return HUGE_VAL;
  return value;
}

double entry_objective(unsigned /*n*/, const double* w, double* grad, void* data) {
  double value = 0.0;
  if (!static_cast<const BlockFunction*>(data)->evaluate(w, &value, grad)) return HUGE_VAL;
  return value;
}

// One constraint per free row: sum of its entries - 1 = 0.
void row_sums(unsigned m, double* result, unsigned n, const double* w, double* grad, void* data) {
  const auto& sizes = static_cast<const BlockFunction*>(data)->row_sizes();
  if (grad != nullptr) std::fill(grad, grad + static_cast<std::size_t>(m) * n, 0.0);
  unsigned offset = 0;
  for (unsigned r = 0; r < m; ++r) {
    double sum = 0.0;
    for (int j = 0; j < sizes[r]; ++j) {
      sum += w[offset + j];
      if (grad != nullptr) grad[static_cast<std::size_t>(r) * n + offset + j] = 1.0;
    }
    result[r] = sum - 1.0;
    offset += static_cast<unsigned>(sizes[r]);
  }
}

bool is_success(nlopt_result r) {
  return r == NLOPT_SUCCESS || r == NLOPT_FTOL_REACHED || r == NLOPT_XTOL_REACHED ||
         r == NLOPT_STOPVAL_REACHED;
}

class NloptMinimizer final : public Minimizer {
 public:
  explicit NloptMinimizer(const CalibrationOptions& options)
      : algorithm_(options.nlopt_algorithm),
        max_evaluations_(4 * options.max_iterations),
        function_tolerance_(options.function_tolerance) {}

  std::string name() const override {
    return algorithm_ == NloptAlgorithm::kLbfgs ? "nlopt-lbfgs" : "nlopt-slsqp";
  }

  MinimizeResult minimize(const BlockFunction& f, double* w) override {
    const int n = f.num_entries();
    nlopt_opt opt = get(n);
    nlopt_set_maxeval(opt, max_evaluations_);
    nlopt_set_ftol_rel(opt, function_tolerance_);
    double value = 0.0;
    nlopt_result result;
    if (algorithm_ == NloptAlgorithm::kLbfgs) {
      LogitFunction logits(f);
      x_.resize(n);
      logits.to_logits(w, x_.data());
      nlopt_set_min_objective(opt, logit_objective, &logits);
      result = nlopt_optimize(opt, x_.data(), &value);
      logits.to_entries(x_.data(), w);
    } else {
      const auto rows = static_cast<unsigned>(f.row_sizes().size());
      nlopt_set_min_objective(opt, entry_objective, const_cast<BlockFunction*>(&f));
      nlopt_remove_equality_constraints(opt);
      tolerances_.assign(rows, 1e-13);
      nlopt_add_equality_mconstraint(opt, rows, row_sums, const_cast<BlockFunction*>(&f),
                                     tolerances_.data());
      for (int i = 0; i < n; ++i) w[i] = std::clamp(w[i], kSlsqpLowerBound, 1.0);
      result = nlopt_optimize(opt, w, &value);
      // Back exactly onto the simplex: the constraint holds only to its tolerance.
      for (int k : f.row_sizes()) {
        double sum = 0.0;
        for (int j = 0; j < k; ++j) sum += w[j] = std::max(w[j], 0.0);
        for (int j = 0; j < k; ++j) w[j] /= sum;
        w += k;
      }
    }
    MinimizeResult r;
    r.success = is_success(result);
    r.message = std::string("NLopt ") + nlopt_result_to_string(result);
    r.evaluations = nlopt_get_numevals(opt);
    r.iterations = r.evaluations;
    return r;
  }

 private:
  nlopt_opt get(int n) {
    Opt& o = opts_[n];
    if (!o) {
      o.reset(nlopt_create(algorithm_ == NloptAlgorithm::kLbfgs ? NLOPT_LD_LBFGS : NLOPT_LD_SLSQP,
                           static_cast<unsigned>(n)));
      if (algorithm_ == NloptAlgorithm::kSlsqp) {
        nlopt_set_lower_bounds1(o.get(), kSlsqpLowerBound);
        nlopt_set_upper_bounds1(o.get(), 1.0);
      }
    }
    return o.get();
  }

  NloptAlgorithm algorithm_;
  int max_evaluations_;
  double function_tolerance_;
  std::map<int, Opt> opts_;
  std::vector<double> x_, tolerances_;
};

}  // namespace

std::unique_ptr<Minimizer> make_nlopt_minimizer(const CalibrationOptions& options) {
  return std::make_unique<NloptMinimizer>(options);
}

}  // namespace fmea::solvers::internal
