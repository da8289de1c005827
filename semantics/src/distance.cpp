#include "fmea/semantics/distance.hpp"

#include <cassert>
#include <cmath>
#include <limits>

namespace fmea::semantics {

RowDistances row_distances(const Matrix& a, const Matrix& b) {
  assert(a.rows() == b.rows() && a.cols() == b.cols() && "tables of different shapes");
  RowDistances d;
  d.l1.resize(a.rows());
  d.max_abs.resize(a.rows());
  d.kl.resize(a.rows());
  for (Eigen::Index r = 0; r < a.rows(); ++r) {
    d.l1[r] = (a.row(r) - b.row(r)).cwiseAbs().sum();
    d.max_abs[r] = a.cols() == 0 ? 0.0 : (a.row(r) - b.row(r)).cwiseAbs().maxCoeff();
    double kl = 0.0;
    for (Eigen::Index c = 0; c < a.cols(); ++c) {
      if (a(r, c) <= 0.0) continue;
      if (b(r, c) <= 0.0) {
        kl = std::numeric_limits<double>::infinity();
        break;
      }
      kl += a(r, c) * std::log(a(r, c) / b(r, c));
    }
    d.kl[r] = kl;
  }
  return d;
}

TableDistance distance(const Tables& a, const Tables& b) {
  assert(a.severity.size() == b.severity.size());
  TableDistance d;
  d.cm = row_distances(a.w_cm, b.w_cm);
  d.me = row_distances(a.w_me, b.w_me);
  d.severity_max_abs =
      a.severity.size() == 0 ? 0.0 : (a.severity - b.severity).cwiseAbs().maxCoeff();
  d.max_abs = std::max(d.cm.max_abs.size() ? d.cm.max_abs.maxCoeff() : 0.0,
                       d.me.max_abs.size() ? d.me.max_abs.maxCoeff() : 0.0);
  d.total_kl = d.cm.kl.sum() + d.me.kl.sum();
  return d;
}

}  // namespace fmea::semantics
