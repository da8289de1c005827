// The calibration problem as the solvers see it: rows of w_cm and w_me with their separable data,
// coupled terms, and the independent blocks they form.
#pragma once

#include "fmea/semantics/tables.hpp"
#include "fmea/solvers/calibration_options.hpp"
#include "fmea/solvers/event_statistics.hpp"
#include "fmea/solvers/objective.hpp"

#include <Eigen/Core>

#include <utility>
#include <vector>

namespace fmea::solvers::internal {

using semantics::Matrix;
using semantics::Tables;

// One row of w_cm or w_me over its supported columns. Its separable data term is
// -sum_j counts[j] log(accuracy * w_j + beta).
struct Row {
  bool cm = true;  // a row of w_cm (cause `index`) or of w_me (mode `index`)
  int index = 0;
  std::vector<int> cols;   // supported columns, ascending
  Eigen::VectorXd anchor;  // floored prior on the support, sums to 1
  Eigen::VectorXd counts;  // on the support
  // EM: expected counts of the coupled terms at the last E-step, a term -sum_j expected[j] log w_j
  // of the surrogate objective.
  Eigen::VectorXd expected;
  bool in_terms = false;  // some coupled term involves this row
  double accuracy = 1.0;
  double beta = 0.0;
  double data_weight = 0.0;  // sum of counts
  int block = -1;

  int size() const { return static_cast<int>(cols.size()); }
  bool is_free() const { return cols.size() >= 2; }
};

// -weight log P for an event whose probability involves several rows. With u = b w_cm:
//   mode only             P = a_m u[mode] + beta_m
//   effect only           P = a_e (u w_me)[effect] + beta_e
//   both (marginal noise) P = sum_m u_m (a_m [m = mode] + beta_m) (a_e w_me[m, effect] + beta_e)
// all of the form P = sum_m u_m k_m v_m + p0, v_m = va w_me[m, effect] + vb (1 with no effect),
// exactly the formulas of calibration_options.hpp also off the simplex.
struct CoupledTerm {
  double weight = 0.0;
  int belief_begin = 0, belief_end = 0;  // range of Problem::beliefs
  int mode = -1, effect = -1;
  int block = -1;
};

struct Block {
  std::vector<int> rows;   // every row of the block, free or not
  std::vector<int> terms;  // coupled terms
  int num_free_rows = 0;
  int num_entries = 0;     // supported entries of the free rows
  double data_weight = 0.0;
  double scale = 1.0;      // the block objective is divided by this for the solvers
  bool has_data() const { return data_weight > 0.0; }
};

class Problem {
 public:
  // Builds rows, terms and blocks; the prior and statistics must match (checked by the caller).
  Problem(const Tables& prior, const EventStatistics& statistics, const CalibrationOptions& options);

  const std::vector<Row>& rows() const { return rows_; }
  const std::vector<CoupledTerm>& terms() const { return terms_; }
  const std::vector<Block>& blocks() const { return blocks_; }
  const DataSummary& summary() const { return summary_; }
  double prior_strength() const { return summary_.prior_strength; }
  int row_of_cause(int c) const { return c; }
  int row_of_mode(int m) const { return num_causes_ + m; }

  // Objective of one block at tables (w_cm, w_me); gradients w.r.t. the dense entries are added
  // into g_cm / g_me when given (only rows of the block are touched). With `surrogate`, the EM
  // surrogate: rows with their expected counts, coupled terms left out.
  ObjectiveValue evaluate(const Block& block, const Matrix& w_cm, const Matrix& w_me,
                          Matrix* g_cm, Matrix* g_me, bool surrogate = false) const;
  // The whole objective, constant terms included.
  ObjectiveValue evaluate_all(const Matrix& w_cm, const Matrix& w_me, Matrix* g_cm,
                              Matrix* g_me) const;

  // EM: sets every row's expected counts from the coupled terms at tables (w_cm, w_me).
  void e_step(const Matrix& w_cm, const Matrix& w_me);
  // EM: the M-step block of one row (no coupled terms, scaled by its data and expected counts).
  Block row_block(int row) const;

 private:
  void add_row_count(int row, int col, double weight);
  int add_term(double weight, const std::vector<std::pair<int, double>>& belief, int mode,
               int effect);
  // Probability of the report is structurally > 0 for some cause with belief > 0.
  bool possible(const std::vector<std::pair<int, double>>& belief, int mode, int effect) const;
  void build_blocks();
  void evaluate_row(const Row& row, const Matrix& w_cm, const Matrix& w_me, bool surrogate,
                    ObjectiveValue* value, Matrix* g_cm, Matrix* g_me) const;
  // Fills u_, k_, v_ for the term and returns P; *va receives the slope of v_m in w_me.
  double term_probability(const CoupledTerm& term, const Matrix& w_cm, const Matrix& w_me,
                          double* va) const;
  void evaluate_term(const CoupledTerm& term, const Matrix& w_cm, const Matrix& w_me,
                     ObjectiveValue* value, Matrix* g_cm, Matrix* g_me) const;
  // Position of column `col` among the supported columns of row `row`, or -1.
  int slot(int row, int col) const { return slot_[row][col]; }

  int num_causes_ = 0, num_modes_ = 0, num_effects_ = 0;
  double mode_accuracy_ = 1.0, mode_beta_ = 0.0, effect_accuracy_ = 1.0, effect_beta_ = 0.0;
  semantics::Support cm_support_, me_support_;
  std::vector<Row> rows_;
  std::vector<std::vector<int>> slot_;
  std::vector<CoupledTerm> terms_;
  std::vector<std::pair<int, double>> beliefs_;
  std::vector<Block> blocks_;
  double constant_data_ = 0.0;  // data terms that do not depend on the tables
  DataSummary summary_;
  mutable Eigen::VectorXd u_, k_, v_;
};

}  // namespace fmea::solvers::internal
