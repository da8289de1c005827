// Intervals of calibrated entries: the Laplace covariance against its closed form where rows
// separate, and coverage by simulation (docs/RESULTS.md, "Interval coverage").
#include "fmea/solvers/intervals.hpp"

#include "fmea/semantics/events.hpp"
#include "fmea/semantics/presets.hpp"
#include "fmea/solvers/calibrator.hpp"
#include "solvers_test_util.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>

namespace fmea::solvers {
namespace {

using semantics::DiagnosticModel;
using semantics::Event;
using semantics::Matrix;
using semantics::Tables;

// A diagnostic that always reports the true mode and effect with confidence 1: the likelihood
// the calibrator assumes without a noise model is then the one the events are drawn from.
DiagnosticModel perfect_diagnostic() {
  DiagnosticModel d;
  d.mode_accuracy = d.effect_accuracy = 1.0;
  d.correct_confidence_low = 1.0;
  return d;
}

TEST(Intervals, MatchTheClosedFormWhereRowsSeparate) {
  // Known causes, modes and effects reported: each row's J is -sum n_j log w_j + K KL(w || a),
  // whose Hessian in the entries is diag(n_j / w_j^2 + K / w_j); its inverse on the tangent space
  // of the simplex is D - D 1 1^T D / (1^T D 1) with D its inverse diagonal.
  const Tables prior = semantics::tables_from_graph(semantics::load_preset("paper-misspecified"));
  const Tables truth = semantics::tables_from_graph(semantics::load_preset("paper-true"));
  const auto events = semantics::simulate_events(truth, 500, 3, perfect_diagnostic());
  CalibrationOptions options;
  const CalibrationReport report = Calibrator(options).calibrate(prior, events);
  ASSERT_TRUE(report.converged);
  const EventStatistics stats = aggregate(events, prior.schema, options.gating);
  const EntryIntervals iv = calibration_intervals(report.tables, prior, stats, options, 0.9);
  const double k = options.prior_strength;
  for (int c = 0; c < prior.num_causes(); ++c) {
    Eigen::VectorXd d = Eigen::VectorXd::Zero(prior.num_modes());
    for (int m = 0; m < prior.num_modes(); ++m) {
      if (!prior.cm_support(c, m)) continue;
      double n = 0.0;
      for (int e = -1; e < prior.num_effects(); ++e) n += stats.count(c, m, e);
      const double w = report.tables.w_cm(c, m);
      d[m] = 1.0 / (n / (w * w) + k / w);
    }
    for (int m = 0; m < prior.num_modes(); ++m) {
      if (!prior.cm_support(c, m)) {
        EXPECT_TRUE(std::isnan(iv.cm_sd(c, m)));
        continue;
      }
      const double variance = d[m] - d[m] * d[m] / d.sum();
      EXPECT_NEAR(iv.cm_sd(c, m), std::sqrt(variance), 1e-5 * std::sqrt(variance))
          << "w_cm(" << c << ", " << m << ")";
      const double w = report.tables.w_cm(c, m);
      EXPECT_LT(iv.cm_lower(c, m), w);
      EXPECT_GT(iv.cm_upper(c, m), w);
      EXPECT_GE(iv.cm_lower(c, m), 0.0);
      EXPECT_LE(iv.cm_upper(c, m), 1.0);
      // On the logit scale the interval is symmetric, z(0.9) = 1.6449 standard errors wide.
      const double logit = std::log(w / (1 - w));
      const double half = 1.6448536269514722 * iv.cm_sd(c, m) / (w * (1 - w));
      EXPECT_NEAR(std::log(iv.cm_upper(c, m) / (1 - iv.cm_upper(c, m))), logit + half, 1e-9);
      EXPECT_NEAR(std::log(iv.cm_lower(c, m) / (1 - iv.cm_lower(c, m))), logit - half, 1e-9);
    }
  }
}

TEST(Intervals, RefuseTablesThatAreNotAnOptimumAndBadLevels) {
  const Tables prior = semantics::tables_from_graph(semantics::load_preset("paper-misspecified"));
  const Tables truth = semantics::tables_from_graph(semantics::load_preset("paper-true"));
  const auto events = semantics::simulate_events(truth, 2000, 4, perfect_diagnostic());
  CalibrationOptions options;
  const EventStatistics stats = aggregate(events, prior.schema, options.gating);
  const CalibrationReport report = Calibrator(options).calibrate(prior, events);
  EXPECT_THROW(calibration_intervals(report.tables, prior, stats, options, 1.0),
               std::invalid_argument);
  EXPECT_THROW(calibration_intervals(report.tables, prior, stats, options, 0.0),
               std::invalid_argument);
  CalibrationOptions bounded = options;
  bounded.max_step = 0.02;
  EXPECT_THROW(calibration_intervals(report.tables, prior, stats, bounded), std::invalid_argument);
}

// Tables drawn from the anchor's own distribution, pi(W) proportional to
// exp(-K sum_rows KL(W_r || W0_r)) over each row's simplex, by rejection from the uniform
// distribution on the simplex (exp(-K KL) <= 1 is the acceptance probability).
Tables draw_from_anchor(const Tables& prior, double k, double floor, std::mt19937_64& rng) {
  Tables t = prior;
  std::exponential_distribution<double> ex(1.0);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  auto draw = [&](Matrix& w, const semantics::Support& support, const Matrix& w0) {
    for (int r = 0; r < w.rows(); ++r) {
      std::vector<int> cols;
      for (int c = 0; c < w.cols(); ++c) {
        if (support(r, c)) cols.push_back(c);
      }
      if (cols.size() < 2) continue;
      Eigen::VectorXd a(cols.size());
      for (std::size_t j = 0; j < cols.size(); ++j) a[j] = std::max(w0(r, cols[j]), floor);
      a /= a.sum();
      Eigen::VectorXd x(cols.size());
      for (;;) {
        for (std::size_t j = 0; j < cols.size(); ++j) x[j] = ex(rng);
        x /= x.sum();
        double kl = 0.0;
        for (std::size_t j = 0; j < cols.size(); ++j) kl += x[j] * std::log(x[j] / a[j]);
        if (u(rng) < std::exp(-k * kl)) break;
      }
      for (std::size_t j = 0; j < cols.size(); ++j) w(r, cols[j]) = x[j];
    }
  };
  draw(t.w_cm, t.cm_support, prior.w_cm);
  draw(t.w_me, t.me_support, prior.w_me);
  return t;
}

struct Coverage {
  long inside = 0, entries = 0;
  // Of those, the entries where the prior is more than 0.05 from the truth.
  long inside_far = 0, entries_far = 0;
  double rate() const { return entries ? static_cast<double>(inside) / entries : 0.0; }
  double rate_far() const { return entries_far ? double(inside_far) / entries_far : 0.0; }
  double rate_near() const {
    return entries > entries_far ? double(inside - inside_far) / (entries - entries_far) : 0.0;
  }
};

// Fraction of the free entries of `truth` inside their 95% interval, over `logs` logs of
// `events` events. truth_of(rng) gives each log's true tables.
template <typename TruthOf>
Coverage coverage(const Tables& prior, TruthOf truth_of, std::size_t events, int logs,
                  std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  CalibrationOptions options;
  Calibrator calibrator(options);
  Coverage cov;
  for (int i = 0; i < logs; ++i) {
    const Tables truth = truth_of(rng);
    const auto log = semantics::simulate_events(truth, events, rng(), perfect_diagnostic());
    const EventStatistics stats = aggregate(log, prior.schema, options.gating);
    const CalibrationReport report = calibrator.calibrate(prior, prior, stats);
    EXPECT_TRUE(report.converged) << report.termination;
    const EntryIntervals iv = calibration_intervals(report.tables, prior, stats, options, 0.95);
    auto count = [&](const Matrix& w, const Matrix& w0, const Matrix& lo, const Matrix& hi,
                     const auto& support) {
      for (int r = 0; r < w.rows(); ++r) {
        if (support.row(r).count() < 2) continue;
        for (int c = 0; c < w.cols(); ++c) {
          if (!support(r, c)) continue;
          const bool inside = w(r, c) >= lo(r, c) && w(r, c) <= hi(r, c);
          const bool far = std::abs(w(r, c) - w0(r, c)) > 0.05;
          ++cov.entries;
          cov.inside += inside;
          cov.entries_far += far;
          cov.inside_far += far && inside;
        }
      }
    };
    count(truth.w_cm, prior.w_cm, iv.cm_lower, iv.cm_upper, truth.cm_support);
    count(truth.w_me, prior.w_me, iv.me_lower, iv.me_upper, truth.me_support);
  }
  return cov;
}

// The intervals claim: given the anchored objective as a posterior, the true entry lies inside
// with probability 0.95. That is checked where the claim's premise holds: the true tables are
// drawn from the anchor (prior strength 20 around the paper's mis-specified prior), then a log
// is simulated from them. 400 logs of 300 events (about 45 free entries each: 18,000 entries).
TEST(IntervalCoverage, NinetyFivePercentIntervalsCoverTheTruthDrawnFromTheAnchor) {
  const Tables prior = semantics::tables_from_graph(semantics::load_preset("paper-misspecified"));
  const CalibrationOptions options;
  auto from_anchor = [&](std::mt19937_64& rng) {
    return draw_from_anchor(prior, options.prior_strength, options.prior_floor, rng);
  };
  const Coverage few = coverage(prior, from_anchor, 20, 400, 11);
  const Coverage some = coverage(prior, from_anchor, 300, 400, 12);
  const Coverage many = coverage(prior, from_anchor, 20000, 100, 13);
  std::printf("coverage of 95%% intervals, truth drawn from the anchor: 20 events %.4f (%ld "
              "entries), 300 events %.4f (%ld), 20000 events %.4f (%ld)\n",
              few.rate(), few.entries, some.rate(), some.entries, many.rate(), many.entries);
  for (const Coverage* c : {&few, &some, &many}) {
    EXPECT_GE(c->rate(), 0.93);
    EXPECT_LE(c->rate(), 0.97);
  }
}

// The frequentist view users meet: the true tables are fixed (paper-true) and the prior is the
// expert's wrong one. The anchor then biases the entries the prior got wrong until the data
// outweighs it, so coverage of those is far below 95% with few events and recovers with many;
// the correct entries are covered at least as often as the nominal level.
TEST(IntervalCoverage, WithAFixedTruthAndAWrongPriorTheWrongEntriesRecoverWithData) {
  const Tables prior = semantics::tables_from_graph(semantics::load_preset("paper-misspecified"));
  const Tables truth = semantics::tables_from_graph(semantics::load_preset("paper-true"));
  auto fixed = [&](std::mt19937_64&) { return truth; };
  const Coverage few = coverage(prior, fixed, 20, 400, 21);
  const Coverage some = coverage(prior, fixed, 300, 400, 22);
  const Coverage many = coverage(prior, fixed, 20000, 100, 23);
  for (const auto& [n, c] : {std::pair{20, &few}, {300, &some}, {20000, &many}}) {
    std::printf("coverage of 95%% intervals, fixed truth paper-true, prior paper-misspecified, "
                "%d events: all %.4f (%ld entries), the %ld the prior gets wrong by > 0.05 "
                "%.4f, the others %.4f\n",
                n, c->rate(), c->entries, c->entries_far / (n == 20000 ? 100 : 400),
                c->rate_far(), c->rate_near());
  }
  // The wrong entries: covered more often as data outweighs the anchor, and nearly at the
  // nominal level with 20,000 events (3,000 per row against 20 pseudo-events).
  EXPECT_LT(few.rate_far(), some.rate_far());
  EXPECT_LT(some.rate_far(), many.rate_far());
  EXPECT_GE(many.rate_far(), 0.90);
  EXPECT_GE(many.rate(), 0.93);
}

}  // namespace
}  // namespace fmea::solvers
