#include "fmea/solvers/calibrator.hpp"

#include "minimizer.hpp"
#include "problem.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace fmea::solvers {
namespace {

using internal::BlockFunction;
using internal::Problem;
using semantics::Matrix;
using semantics::Tables;

// Restarts of a backend that stopped short of options.stationarity_tolerance (LBFGS memory and
// SLSQP's quadratic model start afresh).
constexpr int kMaxRestarts = 2;
// Start entries are kept this far above 0 so that their logits exist.
constexpr double kStartFloor = 1e-12;

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

std::string join(const std::vector<std::string>& ids) {
  std::string s = "[";
  for (std::size_t i = 0; i < ids.size(); ++i) s += (i ? ", " : "") + ids[i];
  return s + "]";
}

void check_tables(const Tables& t, const std::string& what) {
  const std::string problem = t.check(1e-6);
  if (!problem.empty()) throw std::invalid_argument(what + ": " + problem);
}

// Same node ids in the same order (and, if `same_support`, the same links) as the prior.
void check_like_prior(const Tables& prior, const Tables& other, const std::string& what,
                      bool same_support) {
  check_tables(other, what);
  auto ids = [&](const std::vector<std::string>& a, const std::vector<std::string>& b,
                 const char* kind) {
    if (a != b) {
      throw std::invalid_argument(what + " has " + kind + " " + join(b) + ", expected the prior's " +
                                  join(a));
    }
  };
  ids(prior.schema.cause_ids, other.schema.cause_ids, "causes");
  ids(prior.schema.mode_ids, other.schema.mode_ids, "modes");
  ids(prior.schema.effect_ids, other.schema.effect_ids, "effects");
  if (same_support && (prior.cm_support != other.cm_support ||
                       prior.me_support != other.me_support)) {
    throw std::invalid_argument(what + " has other links than the prior (a different support)");
  }
}

std::string block_rows(const Problem& problem, int block, const semantics::Schema& schema) {
  std::string s;
  int shown = 0;
  for (int r : problem.blocks()[block].rows) {
    const auto& row = problem.rows()[r];
    if (!row.is_free()) continue;
    if (shown == 4) {
      s += ", ...";
      break;
    }
    s += (shown++ ? ", " : "") + std::string(row.cm ? "w_cm[" : "w_me[") +
         (row.cm ? schema.cause_ids[row.index] : schema.mode_ids[row.index]) + "]";
  }
  return s;
}

}  // namespace

class Calibrator::Impl {
 public:
  explicit Impl(const CalibrationOptions& options)
      : minimizer(options.backend == CalibrationBackend::kCeres
                      ? internal::make_ceres_minimizer(options)
                      : internal::make_nlopt_minimizer(options)) {}
  std::unique_ptr<internal::Minimizer> minimizer;
};

Calibrator::Calibrator(CalibrationOptions options) : options_(std::move(options)) {
  std::string error;
  if (!options_.is_valid(&error)) throw std::invalid_argument("calibration options: " + error);
  impl_ = std::make_unique<Impl>(options_);
}

Calibrator::~Calibrator() = default;
Calibrator::Calibrator(Calibrator&&) noexcept = default;
Calibrator& Calibrator::operator=(Calibrator&&) noexcept = default;

CalibrationReport Calibrator::calibrate(const Tables& prior,
                                        const std::vector<semantics::Event>& events,
                                        const Tables* reference) {
  check_tables(prior, "prior");
  EventStatistics stats(prior.schema, options_.gating);
  stats.add(events);
  return calibrate(prior, prior, stats, reference);
}

CalibrationReport Calibrator::calibrate(const Tables& prior, const Tables& start,
                                        const EventStatistics& stats, const Tables* reference) {
  const auto t0 = Clock::now();
  check_tables(prior, "prior");
  if (&start != &prior) check_like_prior(prior, start, "start tables", true);
  if (reference != nullptr) check_like_prior(prior, *reference, "reference", false);
  if (stats.num_causes() != prior.num_causes() || stats.num_modes() != prior.num_modes() ||
      stats.num_effects() != prior.num_effects()) {
    std::ostringstream o;
    o << "event statistics are " << stats.num_causes() << "x" << stats.num_modes() << "x"
      << stats.num_effects() << ", the prior " << prior.num_causes() << "x" << prior.num_modes()
      << "x" << prior.num_effects();
    throw std::invalid_argument(o.str());
  }
  if (!(stats.gating() == options_.gating)) {
    std::ostringstream o;
    o << "event statistics were gated with tau_conf " << stats.gating().tau_conf
      << (stats.gating().weight_by_confidence ? " (weighted)" : "") << ", the options say "
      << options_.gating.tau_conf << (options_.gating.weight_by_confidence ? " (weighted)" : "");
    throw std::invalid_argument(o.str());
  }

  CalibrationReport report;
  // Given (accuracy_from_audits false): the options' values, whatever audits the log holds.
  if (options_.accuracy_from_audits) {
    report.accuracy = estimate_accuracy(stats, options_);
  } else {
    report.accuracy = {estimate_accuracy(0, 0, prior.num_modes(), options_.mode_accuracy),
                       estimate_accuracy(0, 0, prior.num_effects(), options_.effect_accuracy)};
    report.accuracy.mode.given = report.accuracy.effect.given = true;
  }
  const CalibrationOptions options = with_accuracy(options_, report.accuracy);
  Problem problem(prior, stats, options);
  report.backend = impl_->minimizer->name();
  report.data = problem.summary();
  report.events = stats.num_events();
  report.events_gated_out = stats.num_gated_out();
  report.events_uninformative = stats.num_uninformative();
  report.belief_events = stats.num_belief_events();

  Matrix w_cm = start.w_cm;
  Matrix w_me = start.w_me;
  for (const auto& row : problem.rows()) {
    if (!row.is_free()) continue;
    auto r = (row.cm ? w_cm : w_me).row(row.index);
    double sum = 0.0;
    for (int col : row.cols) sum += r[col] = std::max(r[col], kStartFloor);
    r /= sum;
  }
  internal::Workspace workspace{Matrix::Zero(prior.num_causes(), prior.num_modes()),
                                Matrix::Zero(prior.num_modes(), prior.num_effects())};
  std::vector<double> w;
  std::vector<std::string> messages(problem.blocks().size());

  // Minimizes one block from the entries in the tables and leaves the result there. A block
  // without data has the (floored) prior as its optimum, or, without anchor, stays as it is.
  auto solve = [&](const internal::Block& block, bool surrogate) -> std::string {
    const BlockFunction f(problem, block, &w_cm, &w_me, &workspace, surrogate);
    w.resize(f.num_entries());
    if (!block.has_data()) {
      if (problem.prior_strength() > 0.0) {
        double* p = w.data();
        for (int r : block.rows) {
          const auto& row = problem.rows()[r];
          if (row.is_free()) p = std::copy(row.anchor.data(), row.anchor.data() + row.size(), p);
        }
        f.write(w.data());
      }
      return "no data: the anchor's optimum";
    }
    f.read(w.data());
    std::string message;
    for (int attempt = 0; attempt <= kMaxRestarts; ++attempt) {
      const auto s0 = Clock::now();
      const internal::MinimizeResult r = impl_->minimizer->minimize(f, w.data());
      report.solve_seconds += seconds_since(s0);
      report.iterations += r.iterations;
      report.evaluations += r.evaluations;
      message = r.message + (attempt > 0 ? " (restart " + std::to_string(attempt) + ")" : "");
      if (internal::kkt_residual(f, w.data()) <= options_.stationarity_tolerance) break;
    }
    f.write(w.data());
    return message;
  };
  // Largest KKT residual of the true objective over the blocks with free rows.
  auto residual_of = [&](int b) {
    const BlockFunction f(problem, problem.blocks()[b], &w_cm, &w_me, &workspace);
    w.resize(f.num_entries());
    f.read(w.data());
    return internal::kkt_residual(f, w.data());
  };

  const int num_blocks = static_cast<int>(problem.blocks().size());
  const bool em = options_.coupled_solve == CoupledSolve::kEm && !problem.terms().empty();
  int em_iterations = 0;
  for (int b = 0; b < num_blocks; ++b) {
    const internal::Block& block = problem.blocks()[b];
    if (block.num_free_rows == 0) continue;
    ++report.blocks;
    if (block.num_free_rows > 1) ++report.coupled_blocks;
    if (!em || block.terms.empty()) messages[b] = solve(block, false);
  }
  if (em) {
    for (em_iterations = 1; em_iterations <= options_.max_em_iterations; ++em_iterations) {
      problem.e_step(w_cm, w_me);
      for (int r = 0; r < static_cast<int>(problem.rows().size()); ++r) {
        const auto& row = problem.rows()[r];
        if (row.is_free() && row.in_terms) solve(problem.row_block(r), true);
      }
      if (em_iterations == options_.max_em_iterations) break;  // checked below anyway
      double residual = 0.0;
      for (int b = 0; b < num_blocks; ++b) {
        if (!problem.blocks()[b].terms.empty()) residual = std::max(residual, residual_of(b));
      }
      if (residual <= options_.stationarity_tolerance) break;
    }
    em_iterations = std::min(em_iterations, options_.max_em_iterations);
    for (int b = 0; b < num_blocks; ++b) {
      if (!problem.blocks()[b].terms.empty()) {
        messages[b] = "EM, " + std::to_string(em_iterations) + " iteration" +
                      (em_iterations == 1 ? "" : "s") + " (max_em_iterations " +
                      std::to_string(options_.max_em_iterations) + ")";
      }
    }
  }

  bool converged = true;
  for (int b = 0; b < num_blocks; ++b) {
    if (problem.blocks()[b].num_free_rows == 0) continue;
    const double residual = residual_of(b);
    report.kkt_residual = std::max(report.kkt_residual, residual);
    if (!(residual <= options_.stationarity_tolerance) && converged) {
      converged = false;
      std::ostringstream o;
      o << "block " << b << " (" << block_rows(problem, b, prior.schema)
        << ") stopped away from the optimum: " << messages[b] << " (KKT residual " << residual
        << ")";
      report.termination = o.str();
    }
  }
  report.converged = converged;
  if (converged) {
    std::ostringstream o;
    o << "converged: " << report.blocks << " block" << (report.blocks == 1 ? "" : "s")
      << " at a stationary point (KKT residual " << report.kkt_residual << ")";
    if (em) o << " after " << em_iterations << " EM iteration" << (em_iterations == 1 ? "" : "s");
    report.termination = o.str();
  }

  // The step bound: each row moves from its start toward its optimum, scaled to max_step.
  report.tables = start;
  Tables& out = report.tables;
  for (const auto& row : problem.rows()) {
    if (!row.is_free()) continue;
    const Matrix& opt = row.cm ? w_cm : w_me;
    auto r = (row.cm ? out.w_cm : out.w_me).row(row.index);
    double largest = 0.0;
    for (int col : row.cols) largest = std::max(largest, std::abs(opt(row.index, col) - r[col]));
    double scale = 1.0;
    if (options_.max_step > 0.0 && largest > options_.max_step) {
      scale = options_.max_step / largest;
      ++report.step_limited_rows;
    }
    for (int col : row.cols) {
      r[col] = scale == 1.0 ? opt(row.index, col) : r[col] + scale * (opt(row.index, col) - r[col]);
    }
    report.max_change_from_start = std::max(report.max_change_from_start, scale * largest);
  }
  out.schema = prior.schema;
  out.severity = prior.severity;

  report.objective = problem.evaluate_all(out.w_cm, out.w_me, nullptr, nullptr);
  report.start_objective = problem.evaluate_all(start.w_cm, start.w_me, nullptr, nullptr);

  report.change_cm = out.w_cm - prior.w_cm;
  report.change_me = out.w_me - prior.w_me;
  auto list_moved = [&](const Matrix& change, const Matrix& before, const Matrix& after,
                        const semantics::Support& support, const Matrix* ref, const char* table) {
    for (Eigen::Index i = 0; i < change.rows(); ++i) {
      for (Eigen::Index j = 0; j < change.cols(); ++j) {
        if (!support(i, j)) continue;
        report.max_abs_change = std::max(report.max_abs_change, std::abs(change(i, j)));
        if (!(std::abs(change(i, j)) > options_.moved_threshold)) continue;
        EntryChange e;
        e.table = table;
        e.row = static_cast<int>(i);
        e.col = static_cast<int>(j);
        e.prior = before(i, j);
        e.calibrated = after(i, j);
        if (ref != nullptr) e.reference = (*ref)(i, j);
        report.moved.push_back(e);
      }
    }
  };
  list_moved(report.change_cm, prior.w_cm, out.w_cm, prior.cm_support,
             reference ? &reference->w_cm : nullptr, "w_cm");
  list_moved(report.change_me, prior.w_me, out.w_me, prior.me_support,
             reference ? &reference->w_me : nullptr, "w_me");
  report.to_prior = semantics::distance(out, prior);
  if (reference != nullptr) {
    report.prior_to_reference = semantics::distance(prior, *reference);
    report.to_reference = semantics::distance(out, *reference);
  }
  report.total_seconds = seconds_since(t0);
  return report;
}

CalibrationReport calibrate(const Tables& prior, const std::vector<semantics::Event>& events,
                            const CalibrationOptions& options, const Tables* reference) {
  return Calibrator(options).calibrate(prior, events, reference);
}

}  // namespace fmea::solvers
