#include "fmea/solvers/intervals.hpp"

#include "fmea/solvers/objective.hpp"
#include "problem.hpp"

#include <Eigen/Cholesky>
#include <nlohmann/json.hpp>
#include <boost/math/distributions/normal.hpp>

#include <algorithm>
#include <cmath>
#include <initializer_list>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <vector>

namespace fmea::solvers {
namespace {

using semantics::Matrix;

// One free supported entry of the tables.
struct Entry {
  bool cm = true;
  int row = 0, col = 0;
  int group = 0;  // its row among the free rows
};

double logistic(double x) { return 1.0 / (1.0 + std::exp(-x)); }

}  // namespace

EntryIntervals calibration_intervals(const semantics::Tables& calibrated,
                                     const semantics::Tables& prior,
                                     const EventStatistics& statistics,
                                     const CalibrationOptions& given_options, double level,
                                     const DiagnosticAccuracy* accuracy) {
  const CalibrationOptions options =
      accuracy != nullptr ? with_accuracy(given_options, *accuracy) : given_options;
  if (!(level > 0.0 && level < 1.0)) {
    throw std::invalid_argument("interval level " + std::to_string(level) +
                                ": expected a number in (0, 1), e.g. 0.95");
  }
  if (options.max_step > 0.0) {
    throw std::invalid_argument(
        "intervals need the optimum of the objective; with max_step > 0 the tables stop short "
        "of it");
  }
  // Checks shapes, supports, gating and options the same way the objective does.
  evaluate_objective(calibrated, prior, statistics, options);
  const internal::Problem problem(prior, statistics, options);

  // The free entries, row by row (rows with one supported entry are fixed at 1).
  std::vector<Entry> entries;
  std::vector<int> group_begin;
  auto collect = [&](const Matrix& w, const semantics::Support& support, bool cm) {
    for (int r = 0; r < w.rows(); ++r) {
      if (support.row(r).count() < 2) continue;
      const int group = static_cast<int>(group_begin.size());
      group_begin.push_back(static_cast<int>(entries.size()));
      for (int c = 0; c < w.cols(); ++c) {
        if (support(r, c)) entries.push_back({cm, r, c, group});
      }
    }
  };
  collect(calibrated.w_cm, calibrated.cm_support, true);
  collect(calibrated.w_me, calibrated.me_support, false);
  group_begin.push_back(static_cast<int>(entries.size()));
  const int n = static_cast<int>(entries.size());

  // Hessian of J in the entries, by central differences of its exact gradient.
  Eigen::MatrixXd hessian = Eigen::MatrixXd::Zero(n, n);
  Matrix w_cm = calibrated.w_cm, w_me = calibrated.w_me;
  Matrix g_cm, g_me;
  auto gradient = [&](Eigen::VectorXd* out) {
    g_cm.setZero(w_cm.rows(), w_cm.cols());
    g_me.setZero(w_me.rows(), w_me.cols());
    problem.evaluate_all(w_cm, w_me, &g_cm, &g_me);
    for (int i = 0; i < n; ++i) {
      (*out)[i] = entries[i].cm ? g_cm(entries[i].row, entries[i].col)
                                : g_me(entries[i].row, entries[i].col);
    }
  };
  Eigen::VectorXd plus(n), minus(n);
  for (int j = 0; j < n; ++j) {
    double& w = entries[j].cm ? w_cm(entries[j].row, entries[j].col)
                              : w_me(entries[j].row, entries[j].col);
    const double w0 = w;
    const double h = 1e-5 * std::max(w0, 1e-12);
    w = w0 + h;
    gradient(&plus);
    w = w0 - h;
    gradient(&minus);
    w = w0;
    hessian.col(j) = (plus - minus) / (2.0 * h);
  }
  hessian = 0.5 * (hessian + hessian.transpose()).eval();

  // The estimated accuracies as further coordinates (after the n entries): J's derivatives in
  // them by differences of objectives rebuilt at a perturbed accuracy (backward differences at 1,
  // where the accuracy cannot grow), plus the audits' information 1 / sd^2.
  std::vector<std::pair<double CalibrationOptions::*, double>> extra;  // field, audit sd
  if (accuracy != nullptr) {
    if (accuracy->mode.estimated && accuracy->mode.sd > 0.0) {
      extra.emplace_back(&CalibrationOptions::mode_accuracy, accuracy->mode.sd);
    }
    if (accuracy->effect.estimated && accuracy->effect.sd > 0.0) {
      extra.emplace_back(&CalibrationOptions::effect_accuracy, accuracy->effect.sd);
    }
  }
  const int q = static_cast<int>(extra.size());
  if (q > 0) {
    Eigen::MatrixXd joint = Eigen::MatrixXd::Zero(n + q, n + q);
    joint.topLeftCorner(n, n) = hessian;
    // J and its gradient in the entries at the calibrated tables, the accuracies shifted.
    auto at = [&](const std::vector<double>& shift, Eigen::VectorXd* g) {
      CalibrationOptions o = options;
      for (int k = 0; k < q; ++k) o.*(extra[static_cast<std::size_t>(k)].first) += shift[k];
      const internal::Problem shifted(prior, statistics, o);
      Matrix gc = Matrix::Zero(w_cm.rows(), w_cm.cols());
      Matrix ge = Matrix::Zero(w_me.rows(), w_me.cols());
      const double value = shifted.evaluate_all(w_cm, w_me, &gc, &ge).total;
      if (g != nullptr) {
        g->resize(n);
        for (int i = 0; i < n; ++i) {
          (*g)[i] = entries[i].cm ? gc(entries[i].row, entries[i].col)
                                  : ge(entries[i].row, entries[i].col);
        }
      }
      return value;
    };
    std::vector<double> step(static_cast<std::size_t>(q), 0.0), sign(step.size(), 1.0);
    for (int k = 0; k < q; ++k) {
      const double a = options.*(extra[static_cast<std::size_t>(k)].first);
      step[k] = 1e-4 * std::max(a, 1e-3);
      sign[k] = a + step[k] <= 1.0 ? 1.0 : -1.0;  // central, or backward at the bound
    }
    auto shift = [&](std::initializer_list<std::pair<int, double>> by) {
      std::vector<double> s(static_cast<std::size_t>(q), 0.0);
      for (const auto& [k, times] : by) s[k] = times * step[k];
      return s;
    };
    const double j0 = at(shift({}), nullptr);
    for (int k = 0; k < q; ++k) {
      Eigen::VectorXd g1, g2;
      double dk2 = 0.0;
      if (sign[k] > 0) {  // central: cross terms and curvature
        const double up = at(shift({{k, 1.0}}), &g1), down = at(shift({{k, -1.0}}), &g2);
        joint.block(0, n + k, n, 1) = (g1 - g2) / (2.0 * step[k]);
        dk2 = (up - 2.0 * j0 + down) / (step[k] * step[k]);
      } else {  // backward, second order
        Eigen::VectorXd g0;
        at(shift({}), &g0);
        const double down = at(shift({{k, -1.0}}), &g1), down2 = at(shift({{k, -2.0}}), &g2);
        joint.block(0, n + k, n, 1) = (3.0 * g0 - 4.0 * g1 + g2) / (2.0 * step[k]);
        dk2 = (j0 - 2.0 * down + down2) / (step[k] * step[k]);
      }
      joint.block(n + k, 0, 1, n) = joint.block(0, n + k, n, 1).transpose();
      const double sd = extra[static_cast<std::size_t>(k)].second;
      joint(n + k, n + k) = dk2 + 1.0 / (sd * sd);
    }
    for (int k = 0; k < q; ++k) {  // the accuracies' cross term
      for (int l = k + 1; l < q; ++l) {
        const double a = at(shift({{k, sign[k]}, {l, sign[l]}}), nullptr);
        const double b = at(shift({{k, sign[k]}}), nullptr);
        const double c = at(shift({{l, sign[l]}}), nullptr);
        const double cross = sign[k] * sign[l] * (a - b - c + j0) / (step[k] * step[l]);
        joint(n + k, n + l) = joint(n + l, n + k) = cross;
      }
    }
    hessian = joint;
  }

  // Tangent space of the simplex: per free row of k entries, the k - 1 directions e_j - e_last;
  // the accuracies (if any) are free coordinates of their own.
  const int groups = static_cast<int>(group_begin.size()) - 1;
  const int m = n - groups + q;
  Eigen::MatrixXd basis = Eigen::MatrixXd::Zero(n + q, m);
  int next_column = 0;
  for (int g = 0; g < groups; ++g) {
    const int last = group_begin[g + 1] - 1;
    for (int j = group_begin[g]; j < last; ++j, ++next_column) {
      basis(j, next_column) = 1.0;
      basis(last, next_column) = -1.0;
    }
  }
  for (int k = 0; k < q; ++k) basis(n + k, next_column++) = 1.0;
  const Eigen::MatrixXd reduced = basis.transpose() * hessian * basis;
  const Eigen::LLT<Eigen::MatrixXd> llt(reduced);
  if (m > 0 && llt.info() != Eigen::Success) {
    throw std::invalid_argument(
        "the objective's Hessian on the simplex is not positive definite at these tables: they "
        "are not at its minimum (calibrate without max_step, to convergence)");
  }
  // Cov(w) = B (B^T H B)^-1 B^T: only its diagonal is needed.
  const Eigen::MatrixXd solved = m > 0 ? llt.solve(basis.transpose()) : Eigen::MatrixXd();
  const double z = boost::math::quantile(boost::math::normal(), 0.5 + 0.5 * level);

  EntryIntervals out;
  out.level = level;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  auto init = [&](const semantics::Tables& t) {
    for (Matrix* x : {&out.cm_sd, &out.cm_lower, &out.cm_upper}) {
      x->setConstant(t.num_causes(), t.num_modes(), nan);
    }
    for (Matrix* x : {&out.me_sd, &out.me_lower, &out.me_upper}) {
      x->setConstant(t.num_modes(), t.num_effects(), nan);
    }
    for (int r = 0; r < t.num_causes(); ++r) {
      if (t.cm_support.row(r).count() != 1) continue;
      for (int c = 0; c < t.num_modes(); ++c) {
        if (t.cm_support(r, c)) out.cm_sd(r, c) = 0.0, out.cm_lower(r, c) = out.cm_upper(r, c) = 1.0;
      }
    }
    for (int r = 0; r < t.num_modes(); ++r) {
      if (t.me_support.row(r).count() != 1) continue;
      for (int c = 0; c < t.num_effects(); ++c) {
        if (t.me_support(r, c)) out.me_sd(r, c) = 0.0, out.me_lower(r, c) = out.me_upper(r, c) = 1.0;
      }
    }
  };
  init(calibrated);
  for (int i = 0; i < n; ++i) {
    const Entry& e = entries[i];
    const double variance = std::max(0.0, basis.row(i).dot(solved.col(i)));
    const double sd = std::sqrt(variance);
    const double w = e.cm ? calibrated.w_cm(e.row, e.col) : calibrated.w_me(e.row, e.col);
    double lower = 0.0, upper = 1.0;
    if (w > 0.0 && w < 1.0) {
      const double logit = std::log(w / (1.0 - w));
      const double half = z * sd / (w * (1.0 - w));
      lower = logistic(logit - half);
      upper = logistic(logit + half);
    }
    (e.cm ? out.cm_sd : out.me_sd)(e.row, e.col) = sd;
    (e.cm ? out.cm_lower : out.me_lower)(e.row, e.col) = lower;
    (e.cm ? out.cm_upper : out.me_upper)(e.row, e.col) = upper;
  }
  return out;
}

}  // namespace fmea::solvers

namespace fmea::solvers {
namespace {

struct Outside {
  bool cm;
  int row, col;
};

std::vector<Outside> outside_entries(const EntryIntervals& iv, const semantics::Tables& prior) {
  std::vector<Outside> out;
  for (bool cm : {true, false}) {
    const Matrix& p = cm ? prior.w_cm : prior.w_me;
    const Matrix& lo = cm ? iv.cm_lower : iv.me_lower;
    const Matrix& hi = cm ? iv.cm_upper : iv.me_upper;
    for (int r = 0; r < p.rows(); ++r) {
      for (int c = 0; c < p.cols(); ++c) {
        if (!std::isnan(lo(r, c)) && (p(r, c) < lo(r, c) || p(r, c) > hi(r, c))) {
          out.push_back({cm, r, c});
        }
      }
    }
  }
  return out;
}

std::string name_of(const semantics::Schema& s, const Outside& e) {
  return e.cm ? "P(" + s.mode_ids[e.col] + " | " + s.cause_ids[e.row] + ")"
              : "P(" + s.effect_ids[e.col] + " | " + s.mode_ids[e.row] + ")";
}

}  // namespace

nlohmann::json intervals_to_json(const EntryIntervals& iv, const semantics::Tables& prior,
                                 const semantics::Tables& calibrated) {
  auto matrix = [](const Matrix& m) {
    nlohmann::json rows = nlohmann::json::array();
    for (int r = 0; r < m.rows(); ++r) {
      nlohmann::json row = nlohmann::json::array();
      for (int c = 0; c < m.cols(); ++c) {
        row.push_back(std::isnan(m(r, c)) ? nlohmann::json(nullptr) : nlohmann::json(m(r, c)));
      }
      rows.push_back(std::move(row));
    }
    return rows;
  };
  nlohmann::json outside = nlohmann::json::array();
  for (const Outside& e : outside_entries(iv, prior)) {
    const auto& s = prior.schema;
    outside.push_back(
        {{"table", e.cm ? "w_cm" : "w_me"},
         {"from", e.cm ? s.cause_ids[e.row] : s.mode_ids[e.row]},
         {"to", e.cm ? s.mode_ids[e.col] : s.effect_ids[e.col]},
         {"prior", (e.cm ? prior.w_cm : prior.w_me)(e.row, e.col)},
         {"calibrated", (e.cm ? calibrated.w_cm : calibrated.w_me)(e.row, e.col)},
         {"lower", (e.cm ? iv.cm_lower : iv.me_lower)(e.row, e.col)},
         {"upper", (e.cm ? iv.cm_upper : iv.me_upper)(e.row, e.col)}});
  }
  return {{"level", iv.level},
          {"method", iv.method},
          {"w_cm_lower", matrix(iv.cm_lower)},
          {"w_cm_upper", matrix(iv.cm_upper)},
          {"w_cm_sd", matrix(iv.cm_sd)},
          {"w_me_lower", matrix(iv.me_lower)},
          {"w_me_upper", matrix(iv.me_upper)},
          {"w_me_sd", matrix(iv.me_sd)},
          {"prior_outside", std::move(outside)}};
}

std::string format_intervals(const EntryIntervals& iv, const semantics::Tables& prior,
                             const semantics::Tables& calibrated) {
  // Every calibrated entry (rows with one link are fixed at 1 and left out), * where the prior
  // lies outside the interval.
  std::vector<Outside> entries;
  for (bool cm : {true, false}) {
    const Matrix& sd = cm ? iv.cm_sd : iv.me_sd;
    for (int r = 0; r < sd.rows(); ++r) {
      for (int c = 0; c < sd.cols(); ++c) {
        if (!std::isnan(sd(r, c)) && sd(r, c) > 0.0) entries.push_back({cm, r, c});
      }
    }
  }
  const std::size_t outside = outside_entries(iv, prior).size();
  std::size_t width = 0;
  for (const Outside& e : entries) width = std::max(width, name_of(prior.schema, e).size());
  std::ostringstream o;
  o << 100.0 * iv.level << "% intervals (" << iv.method << ", docs/worksheets.md) of the "
    << entries.size() << " calibrated entries; * = the prior lies outside (" << outside << "):\n";
  o.setf(std::ios::fixed);
  o.precision(3);
  for (const Outside& e : entries) {
    const double p = (e.cm ? prior.w_cm : prior.w_me)(e.row, e.col);
    const double lo = (e.cm ? iv.cm_lower : iv.me_lower)(e.row, e.col);
    const double hi = (e.cm ? iv.cm_upper : iv.me_upper)(e.row, e.col);
    std::string name = name_of(prior.schema, e);
    name.resize(width, ' ');
    o << "  " << name << "  " << p << " -> " << (e.cm ? calibrated.w_cm : calibrated.w_me)(e.row, e.col)
      << "   [" << lo << ", " << hi << "]" << (p < lo || p > hi ? " *" : "") << "\n";
  }
  return o.str();
}

}  // namespace fmea::solvers
