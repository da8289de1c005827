// Distances between two table sets with the same shape (calibrated vs prior, vs truth).
#pragma once

#include "fmea/semantics/tables.hpp"

namespace fmea::semantics {

struct RowDistances {
  Vector l1;       // per row, sum |a - b|
  Vector max_abs;  // per row, max |a - b|
  Vector kl;       // per row, KL(a || b) = sum a log(a / b); +inf where a > 0 and b = 0
};

struct TableDistance {
  RowDistances cm;
  RowDistances me;
  double severity_max_abs = 0.0;
  double max_abs = 0.0;   // over every entry of both tables
  double total_kl = 0.0;  // sum of per-row KLs of both tables
};

// Row-wise distances of two row-stochastic matrices of equal shape.
RowDistances row_distances(const Matrix& a, const Matrix& b);
// Distances of a to b; shapes must match (asserted).
TableDistance distance(const Tables& a, const Tables& b);

}  // namespace fmea::semantics
