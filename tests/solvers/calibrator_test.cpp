// The Calibrator: closed forms, KKT conditions, agreement of the backends and of the joint and EM
// solves, the step bound, anchoring, the paper's scenario (Tables VII/VIII), and the noise model
// and cause beliefs recovering the truth without bias. Every tolerance is either the solver's
// stopping rule (converged => KKT residual <= 1e-7) or derived from the sampling error.
#include "fmea/solvers/calibrator.hpp"

#include "fmea/semantics/distance.hpp"
#include "fmea/solvers/diagnostic_noise.hpp"
#include "fmea/solvers/objective.hpp"
#include "solvers_test_util.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <set>
#include <string>
#include <tuple>
#include <vector>

namespace fmea::solvers {
namespace {

using semantics::DiagnosticModel;
using semantics::Event;
using semantics::Matrix;
using semantics::Tables;
using semantics::Vector;
using testing::Scenario;

// The stopping rule of the calibrator: a block has converged when the largest gradient component
// in logits of its objective, divided by its weight, is below this.
const double kKkt = CalibrationOptions{}.stationarity_tolerance;

struct Solver {
  std::string name;
  CalibrationBackend backend;
  NloptAlgorithm algorithm;
};

std::vector<Solver> all_solvers() {
  return {{"ceres", CalibrationBackend::kCeres, NloptAlgorithm::kLbfgs},
          {"nlopt_lbfgs", CalibrationBackend::kNlopt, NloptAlgorithm::kLbfgs},
          {"nlopt_slsqp", CalibrationBackend::kNlopt, NloptAlgorithm::kSlsqp}};
}

// SLSQP solves a dense quadratic program over all entries of a block: on the coupled blocks of the
// 30x20x10 graph (hundreds of entries) one solve takes seconds. It is cross-checked there on
// separable data only.
bool too_slow(const std::string& shape, const Solver& solver, bool coupled) {
  return coupled && shape == "random_30x20x10" && solver.algorithm == NloptAlgorithm::kSlsqp &&
         solver.backend == CalibrationBackend::kNlopt;
}

CalibrationOptions with_solver(CalibrationOptions o, const Solver& s) {
  o.backend = s.backend;
  o.nlopt_algorithm = s.algorithm;
  return o;
}

// The kinds of data, from separable (known causes, modes reported) to coupled.
struct Data {
  std::string name;
  double mode_observed = 1.0;
  bool beliefs = false;
  double accuracy = 1.0;  // diagnostic and noise model
};

std::vector<Data> all_data() {
  return {{"separable"}, {"modes_missing", 0.5}, {"beliefs", 0.8, true}, {"noisy", 0.8, false, 0.9}};
}

std::vector<Event> make_events(const Scenario& s, const Data& d, std::size_t n,
                               std::uint64_t seed) {
  DiagnosticModel diag = testing::exact_diagnostic();
  diag.mode_observed = d.mode_observed;
  diag.mode_accuracy = diag.effect_accuracy = d.accuracy;
  diag.wrong_confidence_high = 1.0;  // confidence says nothing: the noise model has to do it
  if (d.beliefs) return testing::belief_events(s.truth, n, seed, 0.7, diag, 40);
  return semantics::simulate_events(s.truth, n, seed, diag);
}

CalibrationOptions options_for(const Data& d) {
  CalibrationOptions o;
  o.gating.tau_conf = 0.0;
  o.mode_accuracy = o.effect_accuracy = d.accuracy;
  return o;
}

// ---- Options -----------------------------------------------------------------------------------

TEST(CalibrationOptionsValidation, NamesTheOptionItsValueAndWhatIsExpected) {
  struct Case {
    void (*set)(CalibrationOptions&);
    const char* expected;
  };
  const Case cases[] = {
      {[](CalibrationOptions& o) { o.prior_strength = -1; }, "prior_strength = -1"},
      {[](CalibrationOptions& o) { o.prior_strength = NAN; }, "prior_strength = nan"},
      {[](CalibrationOptions& o) { o.lambda_kl = -0.5; }, "lambda_kl = -0.5"},
      {[](CalibrationOptions& o) { o.prior_floor = 0; }, "prior_floor = 0"},
      {[](CalibrationOptions& o) { o.gating.tau_conf = 1.5; }, "tau_conf = 1.5"},
      {[](CalibrationOptions& o) { o.mode_accuracy = 0; }, "mode_accuracy = 0"},
      {[](CalibrationOptions& o) { o.effect_accuracy = 1.2; }, "effect_accuracy = 1.2"},
      {[](CalibrationOptions& o) { o.max_step = -0.1; }, "max_step = -0.1"},
      {[](CalibrationOptions& o) { o.max_iterations = 0; }, "max_iterations = 0"},
      {[](CalibrationOptions& o) { o.max_em_iterations = 0; }, "max_em_iterations = 0"},
      {[](CalibrationOptions& o) { o.gradient_tolerance = 0; }, "gradient_tolerance = 0"},
      {[](CalibrationOptions& o) { o.function_tolerance = -1; }, "function_tolerance = -1"},
      {[](CalibrationOptions& o) { o.moved_threshold = -1; }, "moved_threshold = -1"},
  };
  std::string error;
  EXPECT_TRUE(CalibrationOptions{}.is_valid(&error)) << error;
  for (const Case& c : cases) {
    CalibrationOptions o;
    c.set(o);
    error.clear();
    EXPECT_FALSE(o.is_valid(&error)) << c.expected;
    EXPECT_EQ(error.rfind(c.expected, 0), 0u) << error;
    EXPECT_NE(error.find("expected"), std::string::npos) << error;
    try {
      Calibrator calibrator(o);
      ADD_FAILURE() << "accepted " << c.expected;
    } catch (const std::invalid_argument& e) {
      EXPECT_EQ(std::string(e.what()), "calibration options: " + error);
    }
  }
  EXPECT_EQ(parse_calibration_backend("nlopt"), CalibrationBackend::kNlopt);
  EXPECT_THROW(parse_calibration_backend("gurobi"), std::invalid_argument);
  EXPECT_EQ(parse_coupled_solve(to_string(CoupledSolve::kEm)), CoupledSolve::kEm);
}

// ---- Over shapes and solvers ------------------------------------------------------------------

class EveryShapeAndSolver : public ::testing::TestWithParam<std::tuple<std::string, Solver>> {
 protected:
  void SetUp() override { scenario_ = testing::make_scenario(std::get<0>(GetParam())); }
  CalibrationOptions options(CalibrationOptions o = {}) const {
    return with_solver(o, std::get<1>(GetParam()));
  }
  Scenario scenario_;
};

TEST_P(EveryShapeAndSolver, WithoutAnchorKnownCausesGiveTheEmpiricalFrequencies) {
  // 100k events: every supported entry of the random graph is seen (expected counts >= 15).
  const auto events = semantics::simulate_events(scenario_.truth, 100000, 1, testing::exact_diagnostic());
  CalibrationOptions o = options();
  o.prior_strength = 0.0;
  const CalibrationReport r = Calibrator(o).calibrate(scenario_.prior, events);
  ASSERT_TRUE(r.converged) << r.termination;
  // Per row, the objective divided by the row's N is -sum p_hat log w, whose gradient in logits
  // is w - p_hat: the stopping rule bounds |w - p_hat| by kKkt.
  const testing::Counts n = testing::count_events(scenario_.prior, events);
  auto check = [&](const Matrix& w, const Matrix& counts, const Matrix& prior, const char* what) {
    for (Eigen::Index i = 0; i < w.rows(); ++i) {
      const double total = counts.row(i).sum();
      for (Eigen::Index j = 0; j < w.cols(); ++j) {
        const double expected = total > 0.0 ? counts(i, j) / total : prior(i, j);
        EXPECT_NEAR(w(i, j), expected, kKkt) << what << "(" << i << ", " << j << ")";
      }
    }
  };
  check(r.tables.w_cm, n.cm, scenario_.prior.w_cm, "w_cm");
  check(r.tables.w_me, n.me, scenario_.prior.w_me, "w_me");
}

TEST_P(EveryShapeAndSolver, RowsStayOnTheSimplexAndStructuralZerosStayZero) {
  for (const Data& d : all_data()) {
    if (too_slow(std::get<0>(GetParam()), std::get<1>(GetParam()), d.name != "separable")) continue;
    const auto events = make_events(scenario_, d, 4000, 2);
    const CalibrationReport r = Calibrator(options(options_for(d))).calibrate(scenario_.prior, events);
    EXPECT_TRUE(r.converged) << d.name << ": " << r.termination;
    const Tables& t = r.tables;
    EXPECT_EQ(t.check(1e-12), "") << d.name;
    EXPECT_EQ(t.cm_support, scenario_.prior.cm_support);
    EXPECT_EQ(t.me_support, scenario_.prior.me_support);
    EXPECT_EQ(t.severity, scenario_.prior.severity);
    for (Eigen::Index i = 0; i < t.w_cm.rows(); ++i) {
      for (Eigen::Index j = 0; j < t.w_cm.cols(); ++j) {
        if (!t.cm_support(i, j)) {
          EXPECT_EQ(t.w_cm(i, j), 0.0);
        }
      }
    }
    for (Eigen::Index i = 0; i < t.w_me.rows(); ++i) {
      for (Eigen::Index j = 0; j < t.w_me.cols(); ++j) {
        if (!t.me_support(i, j)) {
          EXPECT_EQ(t.w_me(i, j), 0.0);
        }
      }
    }
  }
}

TEST_P(EveryShapeAndSolver, KktConditionsHoldAtTheReturnedPoint) {
  for (const Data& d : all_data()) {
    if (too_slow(std::get<0>(GetParam()), std::get<1>(GetParam()), d.name != "separable")) continue;
    const auto events = make_events(scenario_, d, 4000, 3);
    const CalibrationOptions o = options(options_for(d));
    const CalibrationReport r = Calibrator(o).calibrate(scenario_.prior, events);
    ASSERT_TRUE(r.converged) << d.name << ": " << r.termination;
    const EventStatistics stats = aggregate(events, scenario_.prior.schema, o.gating);
    Matrix g_cm, g_me;
    evaluate_objective(r.tables, scenario_.prior, stats, o, &g_cm, &g_me);
    // On the simplex, stationarity is: within a row, dJ/dw_j is the same on every supported
    // entry (the optimum is interior: the anchor's log term keeps entries above 0). The stopping
    // rule bounds w_j |g_j - sum_i w_i g_i| by kKkt times the block's weight, the weight of its
    // data terms (an event enters at most two: one on w_cm, one on w_me) plus prior_strength
    // per row.
    const double weight = 2.0 * r.data.data_weight +
                          r.data.prior_strength * (scenario_.prior.num_causes() +
                                                   scenario_.prior.num_modes());
    auto check = [&](const Matrix& w, const Matrix& g, const semantics::Support& support,
                     const char* what) {
      for (Eigen::Index i = 0; i < w.rows(); ++i) {
        if (support.row(i).count() < 2) continue;
        double mean = 0.0;
        for (Eigen::Index j = 0; j < w.cols(); ++j) mean += support(i, j) ? w(i, j) * g(i, j) : 0.0;
        for (Eigen::Index j = 0; j < w.cols(); ++j) {
          if (!support(i, j)) continue;
          EXPECT_GT(w(i, j), 0.0);
          EXPECT_LE(w(i, j) * std::abs(g(i, j) - mean), kKkt * weight)
              << d.name << " " << what << "(" << i << ", " << j << ") g " << g(i, j) << " mean "
              << mean;
        }
      }
    };
    check(r.tables.w_cm, g_cm, scenario_.prior.cm_support, "w_cm");
    check(r.tables.w_me, g_me, scenario_.prior.me_support, "w_me");
  }
}

TEST_P(EveryShapeAndSolver, WithoutEventsTheTablesAreThePrior) {
  const CalibrationReport r = Calibrator(options()).calibrate(scenario_.prior, {});
  EXPECT_TRUE(r.converged);
  EXPECT_EQ(r.iterations, 0);
  EXPECT_LE(testing::max_abs_difference(r.tables, scenario_.prior), 1e-15);
  EXPECT_TRUE(r.moved.empty());
}

TEST_P(EveryShapeAndSolver, FewEventsStayNearThePrior) {
  // Per row with N events of frequencies p_hat and anchor K: J(w*) <= J(p0) gives
  // K KL(w* || p0) <= N sum p_hat log(w* / p0) <= N KL(p_hat || p0), and Pinsker
  // (KL >= |.|_1^2 / 2) bounds |w* - p0|_1 by sqrt(2 (N / K) KL(p_hat || p0)).
  const std::size_t n = 3 * static_cast<std::size_t>(scenario_.prior.num_causes());
  const auto events = semantics::simulate_events(scenario_.truth, n, 4, testing::exact_diagnostic());
  const CalibrationOptions o = options();
  const CalibrationReport r = Calibrator(o).calibrate(scenario_.prior, events);
  ASSERT_TRUE(r.converged) << r.termination;
  const testing::Counts counts = testing::count_events(scenario_.prior, events);
  auto check = [&](const Matrix& w, const Matrix& c, const Matrix& p0, const char* what) {
    for (Eigen::Index i = 0; i < w.rows(); ++i) {
      const double total = c.row(i).sum();
      double kl = 0.0;
      for (Eigen::Index j = 0; j < w.cols(); ++j) {
        if (c(i, j) > 0.0) kl += c(i, j) / total * std::log(c(i, j) / total / p0(i, j));
      }
      const double bound = total > 0.0 ? std::sqrt(2.0 * total / o.prior_strength * kl) : 0.0;
      EXPECT_LE((w.row(i) - p0.row(i)).cwiseAbs().sum(), bound + 1e-6) << what << " row " << i;
    }
  };
  check(r.tables.w_cm, counts.cm, scenario_.prior.w_cm, "w_cm");
  check(r.tables.w_me, counts.me, scenario_.prior.w_me, "w_me");
}

TEST_P(EveryShapeAndSolver, ManyEventsFollowTheData) {
  // The same argument from the other side: J(w*) <= J(p_hat) gives
  // N KL(p_hat || w*) <= K KL(p_hat || p0), so |w* - p_hat|_1 <= sqrt(2 (K / N) KL(p_hat || p0)).
  const auto events = semantics::simulate_events(scenario_.truth, 50000, 5, testing::exact_diagnostic());
  const CalibrationOptions o = options();
  const CalibrationReport r = Calibrator(o).calibrate(scenario_.prior, events);
  ASSERT_TRUE(r.converged) << r.termination;
  const testing::Counts counts = testing::count_events(scenario_.prior, events);
  auto check = [&](const Matrix& w, const Matrix& c, const Matrix& p0, const char* what) {
    for (Eigen::Index i = 0; i < w.rows(); ++i) {
      const double total = c.row(i).sum();
      if (total == 0.0) continue;
      double kl = 0.0, distance = 0.0;
      for (Eigen::Index j = 0; j < w.cols(); ++j) {
        if (c(i, j) > 0.0) kl += c(i, j) / total * std::log(c(i, j) / total / p0(i, j));
        distance += std::abs(w(i, j) - c(i, j) / total);
      }
      EXPECT_LE(distance, std::sqrt(2.0 * o.prior_strength / total * kl) + 1e-6)
          << what << " row " << i;
    }
  };
  check(r.tables.w_cm, counts.cm, scenario_.prior.w_cm, "w_cm");
  check(r.tables.w_me, counts.me, scenario_.prior.w_me, "w_me");
}

TEST_P(EveryShapeAndSolver, MaxStepMovesEachRowPartWayTowardItsOptimum) {
  const auto events = semantics::simulate_events(scenario_.truth, 20000, 6, testing::exact_diagnostic());
  Calibrator free_calibrator(options());
  const CalibrationReport optimum = free_calibrator.calibrate(scenario_.prior, events);
  CalibrationOptions o = options();
  o.max_step = 0.5 * optimum.max_change_from_start;
  Calibrator bounded(o);
  const EventStatistics stats = aggregate(events, scenario_.prior.schema, o.gating);
  const CalibrationReport r = bounded.calibrate(scenario_.prior, scenario_.prior, stats);
  EXPECT_LE(r.max_change_from_start, o.max_step + 1e-15);
  EXPECT_LE(testing::max_abs_difference(r.tables, scenario_.prior), o.max_step + 1e-15);
  int limited = 0;
  auto check = [&](const Matrix& out, const Matrix& opt, const Matrix& start) {
    for (Eigen::Index i = 0; i < out.rows(); ++i) {
      const Vector step = (out.row(i) - start.row(i)).transpose();
      const Vector full = (opt.row(i) - start.row(i)).transpose();
      const double largest = full.cwiseAbs().maxCoeff();
      if (largest <= o.max_step) {
        EXPECT_LE((step - full).cwiseAbs().maxCoeff(), 1e-6);
        continue;
      }
      ++limited;
      // The same direction, scaled to max_step (the optimum agrees to solver accuracy).
      EXPECT_NEAR(step.cwiseAbs().maxCoeff(), o.max_step, 1e-12);
      EXPECT_LE((step - full * (o.max_step / largest)).cwiseAbs().maxCoeff(), 1e-6);
    }
  };
  check(r.tables.w_cm, optimum.tables.w_cm, scenario_.prior.w_cm);
  check(r.tables.w_me, optimum.tables.w_me, scenario_.prior.w_me);
  EXPECT_EQ(r.step_limited_rows, limited);
  EXPECT_GT(limited, 0);

  // Bounded steps from where the last one ended reach the optimum (in two steps of this size
  // for the row that moves most, fewer for the others).
  Tables at = r.tables;
  for (int k = 0; k < 3; ++k) at = bounded.calibrate(scenario_.prior, at, stats).tables;
  EXPECT_LE(testing::max_abs_difference(at, optimum.tables), 1e-6);
}

TEST_P(EveryShapeAndSolver, LambdaKlIsPriorStrengthTimesTheNumberOfEvents) {
  const auto events = semantics::simulate_events(scenario_.truth, 5000, 7, DiagnosticModel{});
  CalibrationOptions paper = options();
  paper.lambda_kl = 0.05;
  const CalibrationReport a = Calibrator(paper).calibrate(scenario_.prior, events);
  EXPECT_DOUBLE_EQ(a.data.prior_strength, 0.05 * a.data.data_weight);
  EXPECT_EQ(a.data.events_in_data, static_cast<std::size_t>(a.data.data_weight));
  CalibrationOptions counted = options();
  counted.prior_strength = a.data.prior_strength;
  const CalibrationReport b = Calibrator(counted).calibrate(scenario_.prior, events);
  EXPECT_LE(testing::max_abs_difference(a.tables, b.tables), 1e-12);
}

TEST_P(EveryShapeAndSolver, ReportsChangesMovedEntriesAndDistances) {
  const auto events = semantics::simulate_events(scenario_.truth, 20000, 8, DiagnosticModel{});
  const CalibrationReport r =
      Calibrator(options()).calibrate(scenario_.prior, events, &scenario_.truth);
  EXPECT_EQ(r.events, events.size());
  EXPECT_EQ(r.events_gated_out + r.data.events_in_data + r.data.events_impossible +
                r.events_uninformative,
            events.size());
  EXPECT_LE((r.change_cm - (r.tables.w_cm - scenario_.prior.w_cm)).cwiseAbs().maxCoeff(), 0.0);
  std::size_t moved = 0;
  for (Eigen::Index i = 0; i < r.change_cm.rows(); ++i) {
    for (Eigen::Index j = 0; j < r.change_cm.cols(); ++j) moved += std::abs(r.change_cm(i, j)) > 0.05;
  }
  for (Eigen::Index i = 0; i < r.change_me.rows(); ++i) {
    for (Eigen::Index j = 0; j < r.change_me.cols(); ++j) moved += std::abs(r.change_me(i, j)) > 0.05;
  }
  EXPECT_EQ(r.moved.size(), moved);
  for (const EntryChange& e : r.moved) {
    const Matrix& ref = e.table == "w_cm" ? scenario_.truth.w_cm : scenario_.truth.w_me;
    EXPECT_EQ(e.reference, ref(e.row, e.col));
    EXPECT_GT(std::abs(e.calibrated - e.prior), 0.05);
  }
  ASSERT_TRUE(r.to_reference && r.prior_to_reference);
  EXPECT_LT(r.to_reference->total_kl, r.prior_to_reference->total_kl);
  EXPECT_NEAR(r.to_prior.total_kl, semantics::distance(r.tables, scenario_.prior).total_kl, 1e-12);
  EXPECT_LT(r.objective.total, r.start_objective.total);
}

INSTANTIATE_TEST_SUITE_P(
    ShapesAndSolvers, EveryShapeAndSolver,
    ::testing::Combine(::testing::ValuesIn(testing::scenario_names()),
                       ::testing::ValuesIn(all_solvers())),
    [](const auto& info) { return std::get<0>(info.param) + "_" + std::get<1>(info.param).name; });

// ---- Agreement ----------------------------------------------------------------------------------

class Agreement : public ::testing::TestWithParam<std::tuple<std::string, Data>> {};

TEST_P(Agreement, BackendsAndCoupledSolvesReachTheSameOptimum) {
  const Scenario s = testing::make_scenario(std::get<0>(GetParam()));
  const Data& d = std::get<1>(GetParam());
  const auto events = make_events(s, d, 6000, 9);
  std::vector<CalibrationOptions> variants;
  for (const Solver& solver : all_solvers()) {
    if (!too_slow(s.name, solver, d.name != "separable")) {
      variants.push_back(with_solver(options_for(d), solver));
    }
  }
  CalibrationOptions em = options_for(d);
  em.coupled_solve = CoupledSolve::kEm;
  variants.push_back(em);
  const CalibrationReport reference = Calibrator(variants[0]).calibrate(s.prior, events);
  ASSERT_TRUE(reference.converged) << reference.termination;
  for (std::size_t k = 1; k < variants.size(); ++k) {
    const CalibrationReport r = Calibrator(variants[k]).calibrate(s.prior, events);
    const std::string what = r.backend + (k + 1 == variants.size() ? " em" : "");
    ASSERT_TRUE(r.converged) << what << ": " << r.termination;
    EXPECT_NEAR(r.objective.total, reference.objective.total, 1e-6)
        << what << " kkt " << r.kkt_residual << " vs " << reference.kkt_residual;
    EXPECT_LE(testing::max_abs_difference(r.tables, reference.tables), 1e-4) << what;
  }
}

INSTANTIATE_TEST_SUITE_P(
    ShapesAndData, Agreement,
    ::testing::Combine(::testing::ValuesIn(testing::scenario_names()),
                       ::testing::ValuesIn(all_data())),
    [](const auto& info) { return std::get<0>(info.param) + "_" + std::get<1>(info.param).name; });

// ---- The paper's scenario (Tables VII and VIII) ------------------------------------------------

// Entries the mis-specified prior gets wrong, as (table, row, col).
std::set<std::tuple<std::string, int, int>> misspecified(const Tables& prior, const Tables& truth) {
  std::set<std::tuple<std::string, int, int>> wrong;
  for (int i = 0; i < prior.num_causes(); ++i) {
    for (int j = 0; j < prior.num_modes(); ++j) {
      if (std::abs(prior.w_cm(i, j) - truth.w_cm(i, j)) > 1e-9) wrong.insert({"w_cm", i, j});
    }
  }
  for (int i = 0; i < prior.num_modes(); ++i) {
    for (int j = 0; j < prior.num_effects(); ++j) {
      if (std::abs(prior.w_me(i, j) - truth.w_me(i, j)) > 1e-9) wrong.insert({"w_me", i, j});
    }
  }
  return wrong;
}

class PaperScenario : public ::testing::TestWithParam<Solver> {};

TEST_P(PaperScenario, CorrectsTheMisspecifiedLinksAndLeavesTheOthers) {
  const Tables truth = testing::paper_true();
  const Tables prior = testing::paper_misspecified();
  const auto wrong = misspecified(prior, truth);
  ASSERT_EQ(wrong.size(), 12u);  // 6 entries of Table VII, 6 of Table VIII
  const DiagnosticModel diagnostic;  // the default simulated diagnostic
  CalibrationOptions o = with_solver(CalibrationOptions{}, GetParam());
  // The noise model with the accuracy of the reports the gate lets through (about 0.981 here):
  // what removes the bias of the few wrong reports above tau_conf.
  const GatedAccuracy gated = gated_report_accuracy(diagnostic, prior.num_modes(),
                                                    prior.num_effects(), o.gating.tau_conf);
  o.mode_accuracy = gated.mode_accuracy;
  o.effect_accuracy = gated.effect_accuracy;
  Calibrator calibrator(o);
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    const auto events = semantics::simulate_events(truth, 20000, seed, diagnostic);
    const CalibrationReport r = calibrator.calibrate(prior, events, &truth);
    ASSERT_TRUE(r.converged) << r.termination;
    std::set<std::tuple<std::string, int, int>> moved;
    for (const EntryChange& e : r.moved) moved.insert({e.table, e.row, e.col});
    EXPECT_EQ(moved, wrong) << "seed " << seed;
    auto check = [&](const Matrix& out, const Matrix& p0, const Matrix& t, const char* table) {
      for (Eigen::Index i = 0; i < out.rows(); ++i) {
        for (Eigen::Index j = 0; j < out.cols(); ++j) {
          if (wrong.count({table, static_cast<int>(i), static_cast<int>(j)})) {
            EXPECT_LE(std::abs(out(i, j) - t(i, j)), 0.05)
                << table << "(" << i << ", " << j << ") seed " << seed;
          } else {
            EXPECT_LT(std::abs(out(i, j) - p0(i, j)), 0.03)
                << table << "(" << i << ", " << j << ") seed " << seed;
          }
        }
      }
    };
    check(r.tables.w_cm, prior.w_cm, truth.w_cm, "w_cm");
    check(r.tables.w_me, prior.w_me, truth.w_me, "w_me");
  }
}

TEST_P(PaperScenario, WithDefaultOptionsTheMisspecifiedLinksAreStillCorrected) {
  // No noise model: the ~1.5% of wrong reports above the gate pull entries toward uniform by up
  // to about 0.015 * 0.6, well inside the 0.05 tolerance.
  const Tables truth = testing::paper_true();
  const Tables prior = testing::paper_misspecified();
  const auto wrong = misspecified(prior, truth);
  Calibrator calibrator(with_solver(CalibrationOptions{}, GetParam()));
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    const auto events = semantics::simulate_events(truth, 20000, seed, DiagnosticModel{});
    const CalibrationReport r = calibrator.calibrate(prior, events, &truth);
    for (const auto& [table, i, j] : wrong) {
      const double out = table == "w_cm" ? r.tables.w_cm(i, j) : r.tables.w_me(i, j);
      const double t = table == "w_cm" ? truth.w_cm(i, j) : truth.w_me(i, j);
      EXPECT_LE(std::abs(out - t), 0.05) << table << "(" << i << ", " << j << ") seed " << seed;
    }
  }
}

TEST_P(PaperScenario, WithFewEventsTheTablesStayCloserToThePriorThanToTheTruth) {
  const Tables truth = testing::paper_true();
  const Tables prior = testing::paper_misspecified();
  const auto events = semantics::simulate_events(truth, 30, 1, DiagnosticModel{});
  const CalibrationReport r =
      Calibrator(with_solver(CalibrationOptions{}, GetParam())).calibrate(prior, events, &truth);
  ASSERT_TRUE(r.converged);
  EXPECT_LT(r.to_prior.max_abs, r.to_reference->max_abs);
  EXPECT_LT(r.to_prior.max_abs, 0.2);
}

INSTANTIATE_TEST_SUITE_P(Solvers, PaperScenario, ::testing::ValuesIn(all_solvers()),
                         [](const auto& info) { return info.param.name; });

// ---- Unbiasedness over replicates --------------------------------------------------------------

// Mean and standard error over replicates of every entry's error (estimate - truth).
struct Replicates {
  Matrix mean_cm, mean_me, se_cm, se_me;
};

template <typename MakeEvents>
Replicates replicate(const Tables& truth, const Tables& start, const CalibrationOptions& o, int n,
                     MakeEvents make) {
  Matrix s_cm = Matrix::Zero(truth.num_causes(), truth.num_modes()), q_cm = s_cm;
  Matrix s_me = Matrix::Zero(truth.num_modes(), truth.num_effects()), q_me = s_me;
  Calibrator calibrator(o);
  for (int k = 0; k < n; ++k) {
    const CalibrationReport r = calibrator.calibrate(start, make(static_cast<std::uint64_t>(100 + k)));
    EXPECT_TRUE(r.converged) << r.termination;
    const Matrix e_cm = r.tables.w_cm - truth.w_cm, e_me = r.tables.w_me - truth.w_me;
    s_cm += e_cm;
    q_cm += e_cm.cwiseProduct(e_cm);
    s_me += e_me;
    q_me += e_me.cwiseProduct(e_me);
  }
  Replicates out;
  out.mean_cm = s_cm / n;
  out.mean_me = s_me / n;
  auto se = [n](const Matrix& s, const Matrix& q) {
    const Matrix var = (q - s.cwiseProduct(s) / n) / (n - 1);
    return Matrix((var / n).cwiseSqrt());
  };
  out.se_cm = se(s_cm, q_cm);
  out.se_me = se(s_me, q_me);
  return out;
}

// |mean error| <= 5 standard errors on every entry (Student t with 15 degrees of freedom:
// P(|t| > 5) = 1.6e-4 per entry); entries with no spread must be exact.
void expect_unbiased(const Matrix& mean, const Matrix& se, const char* what) {
  for (Eigen::Index i = 0; i < mean.rows(); ++i) {
    for (Eigen::Index j = 0; j < mean.cols(); ++j) {
      EXPECT_LE(std::abs(mean(i, j)), 5.0 * se(i, j) + 1e-9)
          << what << "(" << i << ", " << j << ") mean error " << mean(i, j) << " se " << se(i, j);
    }
  }
}

constexpr int kReplicates = 16;

TEST(NoiseModel, MakesNoisyReportsUnbiasedAndWithoutItTheyBiasTowardUniform) {
  const Tables truth = testing::paper_true();
  // Confidence carries no information, so nothing can be gated away: 20% of reports are noise.
  DiagnosticModel d;
  d.mode_accuracy = d.effect_accuracy = 0.8;
  d.correct_confidence_low = 0.0;
  d.wrong_confidence_high = 1.0;
  auto make = [&](std::uint64_t seed) { return semantics::simulate_events(truth, 20000, seed, d); };
  CalibrationOptions o;
  o.gating.tau_conf = 0.0;
  o.prior_strength = 0.0;  // maximum likelihood: no anchor bias to allow for
  o.mode_accuracy = o.effect_accuracy = 0.8;
  const Replicates marginal = replicate(truth, testing::paper_misspecified(), o, kReplicates, make);
  expect_unbiased(marginal.mean_cm, marginal.se_cm, "marginal w_cm");
  expect_unbiased(marginal.mean_me, marginal.se_me, "marginal w_me");

  // Without the model the reported modes of cause c follow a p + (1 - a) / |M| exactly, and the
  // estimate is that distribution.
  o.mode_accuracy = o.effect_accuracy = 1.0;
  const Replicates naive = replicate(truth, testing::paper_misspecified(), o, kReplicates, make);
  const double m = truth.num_modes();
  const Matrix predicted = (0.8 * truth.w_cm.array() + 0.2 / m).matrix() - truth.w_cm;
  expect_unbiased(naive.mean_cm - predicted, naive.se_cm, "naive w_cm vs predicted bias");
  EXPECT_GT((naive.mean_cm.cwiseAbs().array() / (naive.se_cm.array() + 1e-12)).maxCoeff(), 10.0);
}

TEST(NoiseModel, TheFactorizedFormCreditsEffectsOfMisreportedModesToTheWrongRow) {
  const Tables truth = testing::paper_true();
  DiagnosticModel d;
  d.mode_accuracy = 0.7;
  d.effect_accuracy = 1.0;
  d.correct_confidence_low = 0.0;
  d.wrong_confidence_high = 1.0;
  auto make = [&](std::uint64_t seed) { return semantics::simulate_events(truth, 20000, seed, d); };
  CalibrationOptions o;
  o.gating.tau_conf = 0.0;
  o.prior_strength = 0.0;
  o.mode_accuracy = 0.7;
  const Replicates marginal = replicate(truth, testing::paper_misspecified(), o, kReplicates, make);
  expect_unbiased(marginal.mean_me, marginal.se_me, "marginal w_me");
  o.noise_model = NoiseModel::kFactorized;
  const Replicates factorized = replicate(truth, testing::paper_misspecified(), o, kReplicates, make);
  expect_unbiased(factorized.mean_cm, factorized.se_cm, "factorized w_cm");
  EXPECT_GT((factorized.mean_me.cwiseAbs().array() / (factorized.se_me.array() + 1e-12)).maxCoeff(),
            10.0);
}

TEST(CauseBeliefs, BeliefEventsRecoverTheTablesWithoutBias) {
  for (const std::string name : {"dense_2x2x2", "paper_6x5x4"}) {
    const Scenario s = testing::make_scenario(name);
    DiagnosticModel d = testing::exact_diagnostic();
    d.mode_observed = 0.7;
    auto make = [&](std::uint64_t seed) { return testing::belief_events(s.truth, 20000, seed, 0.6, d, 60); };
    CalibrationOptions o;
    o.prior_strength = 0.0;
    for (const CoupledSolve solve : {CoupledSolve::kJoint, CoupledSolve::kEm}) {
      o.coupled_solve = solve;
      const Replicates r = replicate(s.truth, s.prior, o, kReplicates, make);
      expect_unbiased(r.mean_cm, r.se_cm, (name + " w_cm " + std::string(to_string(solve))).c_str());
      expect_unbiased(r.mean_me, r.se_me, (name + " w_me " + std::string(to_string(solve))).c_str());
    }
  }
}

// ---- Inputs ---------------------------------------------------------------------------------------

TEST(CalibratorInputs, MismatchedTablesAndStatisticsAreNamed) {
  const Tables prior = testing::paper_misspecified();
  Calibrator calibrator;
  const Tables other = testing::random_tables(2, 2, 2, 1, 1.0);
  auto message = [](auto&& f) {
    try {
      f();
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  const EventStatistics stats(prior.schema);
  EXPECT_NE(message([&] { calibrator.calibrate(prior, other, stats); }).find("start tables has causes [c0, c1], expected the prior's [slippery_terrain"),
            std::string::npos);
  EXPECT_NE(message([&] { calibrator.calibrate(prior, prior, stats, &other); }).find("reference has causes"),
            std::string::npos);
  const EventStatistics wrong_gate(prior.schema, EventGating{0.2, false});
  EXPECT_NE(message([&] { calibrator.calibrate(prior, prior, wrong_gate); }).find("gated with tau_conf 0.2"),
            std::string::npos);
  Tables broken = prior;
  broken.w_cm(0, 0) += 0.1;
  EXPECT_NE(message([&] { calibrator.calibrate(broken, std::vector<Event>{}); }).find("prior: w_cm row slippery_terrain sums to"),
            std::string::npos);
}

TEST(CalibratorInputs, ACalibratorGivesTheSameResultEveryCall) {
  const Tables prior = testing::paper_misspecified();
  const auto events = semantics::simulate_events(testing::paper_true(), 5000, 3, DiagnosticModel{});
  for (const Solver& s : all_solvers()) {
    Calibrator calibrator(with_solver(CalibrationOptions{}, s));
    const CalibrationReport a = calibrator.calibrate(prior, events);
    const CalibrationReport b = calibrator.calibrate(prior, events);
    EXPECT_EQ(a.tables.w_cm, b.tables.w_cm) << s.name;
    EXPECT_EQ(a.tables.w_me, b.tables.w_me) << s.name;
    EXPECT_EQ(a.iterations, b.iterations) << s.name;
  }
}

}  // namespace
}  // namespace fmea::solvers
