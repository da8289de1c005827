// What a backend minimizes (one block of the problem) and the interface every backend implements.
#pragma once

#include "problem.hpp"

#include <memory>
#include <string>
#include <vector>

namespace fmea::solvers::internal {

// Gradients of the block objective w.r.t. the dense tables; shared by the blocks of one solve.
struct Workspace {
  Matrix g_cm, g_me;
};

// One block's objective divided by the block's scale, as a function of the supported entries of
// its free rows (row after row, columns ascending). Evaluating writes the entries into the tables.
class BlockFunction {
 public:
  // With `surrogate`, the EM surrogate of the block (see Problem::evaluate).
  BlockFunction(const Problem& problem, Block block, Matrix* w_cm, Matrix* w_me,
                Workspace* workspace, bool surrogate = false);

  int num_entries() const { return num_entries_; }
  // Number of entries of each free row, in order.
  const std::vector<int>& row_sizes() const { return sizes_; }
  // Value and (when grad is not null) gradient; false if either is not finite.
  bool evaluate(const double* w, double* value, double* grad) const;
  // The block's entries as they are in the tables / into the tables.
  void read(double* w) const;
  void write(const double* w) const;

 private:
  const Problem& problem_;
  Block block_;
  bool surrogate_;
  Matrix* w_cm_;
  Matrix* w_me_;
  Workspace* workspace_;
  std::vector<const Row*> free_rows_;
  std::vector<int> sizes_;
  int num_entries_ = 0;
  double scale_ = 1.0;
};

// The same function of per-row softmax logits x: w_row = softmax(x_row). Rows are on the simplex
// for every x, and unconstrained solvers apply.
class LogitFunction {
 public:
  explicit LogitFunction(const BlockFunction& f);
  int num_parameters() const { return f_.num_entries(); }
  bool evaluate(const double* x, double* value, double* grad) const;
  void to_logits(const double* w, double* x) const;
  void to_entries(const double* x, double* w) const;

 private:
  const BlockFunction& f_;
  mutable std::vector<double> w_, g_;
};

// Largest |d f / d x| in logits at entries w: zero exactly at a KKT point on the simplex.
double kkt_residual(const BlockFunction& f, const double* w);

struct MinimizeResult {
  bool success = false;  // the backend reports convergence
  std::string message;   // the backend's own words
  int iterations = 0;
  int evaluations = 0;
};

class Minimizer {
 public:
  virtual ~Minimizer() = default;
  virtual std::string name() const = 0;
  // Minimizes f from the entries in w; leaves the best point in w, every row on the simplex.
  virtual MinimizeResult minimize(const BlockFunction& f, double* w) = 0;
};

std::unique_ptr<Minimizer> make_ceres_minimizer(const CalibrationOptions& options);
std::unique_ptr<Minimizer> make_nlopt_minimizer(const CalibrationOptions& options);

}  // namespace fmea::solvers::internal
