#include "minimizer.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

namespace fmea::solvers::internal {

BlockFunction::BlockFunction(const Problem& problem, Block block, Matrix* w_cm, Matrix* w_me,
                             Workspace* workspace, bool surrogate)
    : problem_(problem),
      block_(std::move(block)),
      surrogate_(surrogate),
      w_cm_(w_cm),
      w_me_(w_me),
      workspace_(workspace) {
  for (int r : block_.rows) {
    const Row& row = problem.rows()[r];
    if (!row.is_free()) continue;
    free_rows_.push_back(&row);
    sizes_.push_back(row.size());
    num_entries_ += row.size();
  }
  scale_ = block_.scale;
}

void BlockFunction::read(double* w) const {
  for (const Row* row : free_rows_) {
    const Matrix& t = row->cm ? *w_cm_ : *w_me_;
    for (int col : row->cols) *w++ = t(row->index, col);
  }
}

void BlockFunction::write(const double* w) const {
  for (const Row* row : free_rows_) {
    Matrix& t = row->cm ? *w_cm_ : *w_me_;
    for (int col : row->cols) t(row->index, col) = *w++;
  }
}

bool BlockFunction::evaluate(const double* w, double* value, double* grad) const {
  write(w);
  Matrix& g_cm = workspace_->g_cm;
  Matrix& g_me = workspace_->g_me;
  for (int r : block_.rows) {
    const Row& row = problem_.rows()[r];
    (row.cm ? g_cm : g_me).row(row.index).setZero();
  }
  const ObjectiveValue v = problem_.evaluate(block_, *w_cm_, *w_me_, &g_cm, &g_me, surrogate_);
  *value = v.total / scale_;
  if (!std::isfinite(*value)) return false;
  if (grad == nullptr) return true;
  bool finite = true;
  for (const Row* row : free_rows_) {
    const Matrix& g = row->cm ? g_cm : g_me;
    for (int col : row->cols) {
      *grad = g(row->index, col) / scale_;
      finite = finite && std::isfinite(*grad);
      ++grad;
    }
  }
  return finite;
}

LogitFunction::LogitFunction(const BlockFunction& f)
    : f_(f), w_(f.num_entries()), g_(f.num_entries()) {}

void LogitFunction::to_logits(const double* w, double* x) const {
  for (int i = 0; i < f_.num_entries(); ++i) x[i] = std::log(std::max(w[i], 1e-300));
}

void LogitFunction::to_entries(const double* x, double* w) const {
  for (int k : f_.row_sizes()) {
    const double top = *std::max_element(x, x + k);
    double sum = 0.0;
    for (int j = 0; j < k; ++j) sum += w[j] = std::exp(x[j] - top);
    for (int j = 0; j < k; ++j) w[j] /= sum;
    x += k;
    w += k;
  }
}

bool LogitFunction::evaluate(const double* x, double* value, double* grad) const {
  to_entries(x, w_.data());
  if (!f_.evaluate(w_.data(), value, grad != nullptr ? g_.data() : nullptr)) return false;
  if (grad == nullptr) return true;
  // d f / d x_j = w_j (g_j - sum_i w_i g_i) within each row.
  const double* w = w_.data();
  const double* g = g_.data();
  for (int k : f_.row_sizes()) {
    double mean = 0.0;
    for (int j = 0; j < k; ++j) mean += w[j] * g[j];
    for (int j = 0; j < k; ++j) grad[j] = w[j] * (g[j] - mean);
    w += k;
    g += k;
    grad += k;
  }
  return true;
}

double kkt_residual(const BlockFunction& f, const double* w) {
  LogitFunction lf(f);
  std::vector<double> x(f.num_entries()), grad(f.num_entries());
  lf.to_logits(w, x.data());
  double value = 0.0;
  if (!lf.evaluate(x.data(), &value, grad.data())) return std::numeric_limits<double>::infinity();
  double r = 0.0;
  for (double gi : grad) r = std::max(r, std::abs(gi));
  return r;
}

}  // namespace fmea::solvers::internal
