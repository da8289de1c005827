// The objective J: its value against a direct per-event computation of the formulas in
// calibration_options.hpp (no aggregation, no blocks), and its gradient against finite
// differences, for every kind of data term, over the three shapes.
#include "fmea/solvers/objective.hpp"

#include "fmea/semantics/distance.hpp"
#include "solvers_test_util.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>
#include <tuple>
#include <vector>

namespace fmea::solvers {
namespace {

using semantics::Event;
using semantics::Matrix;
using semantics::Tables;
using semantics::Vector;

// -log P(report | belief) straight from the formulas, for a data term that exists (P > 0).
double event_nll(const Tables& w, const Event& e, const CalibrationOptions& o) {
  const int nc = w.num_causes(), nm = w.num_modes(), ne = w.num_effects();
  Vector b = Vector::Zero(nc);
  if (e.cause >= 0) {
    b[e.cause] = 1.0;
  } else {
    b = e.cause_belief;
  }
  const Vector p_mode = (b.transpose() * w.w_cm).transpose();  // (b w_cm)
  const double am = o.mode_accuracy, bm = (1.0 - am) / nm;
  const double ae = o.effect_accuracy, be = (1.0 - ae) / ne;
  if (e.mode >= 0 && e.effect < 0) return -std::log(am * p_mode[e.mode] + bm);
  if (e.mode < 0 && e.effect >= 0) {
    const double p_effect = p_mode.dot(w.w_me.col(e.effect));
    return -std::log(ae * p_effect + be);
  }
  if (e.mode < 0 && e.effect < 0) return 0.0;
  if (am == 1.0 || o.noise_model == NoiseModel::kFactorized) {
    return -std::log(am * p_mode[e.mode] + bm) - std::log(ae * w.w_me(e.mode, e.effect) + be);
  }
  double p = 0.0;
  for (int m = 0; m < nm; ++m) {
    p += p_mode[m] * (am * (m == e.mode) + bm) * (ae * w.w_me(m, e.effect) + be);
  }
  return -std::log(p);
}

// J from the formulas. Events with probability 0 at the prior (structurally impossible: the
// random graph's diagnostic reports modes a cause has no link to) are left out and counted.
double direct_objective(const Tables& w, const Tables& prior, const std::vector<Event>& events,
                        const CalibrationOptions& o, std::size_t* impossible = nullptr) {
  double data = 0.0, weight = 0.0;
  if (impossible != nullptr) *impossible = 0;
  for (const Event& e : events) {
    if (e.confidence < o.gating.tau_conf || (e.mode < 0 && e.effect < 0)) continue;
    if (!std::isfinite(event_nll(prior, e, o))) {
      if (impossible != nullptr) ++*impossible;
      continue;
    }
    const double x = o.gating.weight_by_confidence ? e.confidence : 1.0;
    data += x * event_nll(w, e, o);
    weight += x;
  }
  const double strength = o.lambda_kl ? *o.lambda_kl * weight : o.prior_strength;
  return data + strength * semantics::distance(w, prior).total_kl;
}

// Tables between truth and prior, so that neither term of J is at a special point.
Tables midpoint(const testing::Scenario& s) {
  Tables t = s.prior;
  t.w_cm = 0.5 * (s.prior.w_cm + s.truth.w_cm);
  t.w_me = 0.5 * (s.prior.w_me + s.truth.w_me);
  return t;
}

struct DataKind {
  std::string name;
  double mode_observed = 1.0;
  bool beliefs = false;
  double accuracy = 1.0;
  NoiseModel noise = NoiseModel::kMarginal;
  bool weighted = false;
  bool lambda = false;
};

std::vector<DataKind> data_kinds() {
  return {{"modes_reported"},
          {"some_modes_missing", 0.6},
          {"beliefs", 0.7, true},
          {"marginal_noise", 0.8, false, 0.85},
          {"factorized_noise", 0.8, true, 0.85, NoiseModel::kFactorized},
          {"confidence_weights_lambda_kl", 0.8, false, 1.0, NoiseModel::kMarginal, true, true}};
}

class Objective
    : public ::testing::TestWithParam<std::tuple<std::string, DataKind>> {
 protected:
  void SetUp() override {
    scenario_ = testing::make_scenario(std::get<0>(GetParam()));
    const DataKind& kind = std::get<1>(GetParam());
    semantics::DiagnosticModel d;
    d.mode_observed = kind.mode_observed;
    d.effect_observed = 0.9;
    events_ = kind.beliefs ? testing::belief_events(scenario_.truth, 1500, 21, 0.6, d)
                           : semantics::simulate_events(scenario_.truth, 1500, 21, d);
    options_.mode_accuracy = options_.effect_accuracy = kind.accuracy;
    options_.noise_model = kind.noise;
    options_.gating.weight_by_confidence = kind.weighted;
    if (kind.lambda) options_.lambda_kl = 0.05;
    stats_ = aggregate(events_, scenario_.prior.schema, options_.gating);
  }
  testing::Scenario scenario_;
  std::vector<Event> events_;
  CalibrationOptions options_;
  EventStatistics stats_;
};

TEST_P(Objective, EqualsTheFormulasEvaluatedEventByEvent) {
  const Tables at = midpoint(scenario_);
  DataSummary summary;
  const ObjectiveValue v =
      evaluate_objective(at, scenario_.prior, stats_, options_, nullptr, nullptr, &summary);
  std::size_t impossible = 0;
  const double direct = direct_objective(at, scenario_.prior, events_, options_, &impossible);
  EXPECT_NEAR(v.total, direct, 1e-10 * std::abs(direct));
  EXPECT_NEAR(v.data + v.anchor, v.total, 1e-12 * std::abs(v.total));
  EXPECT_EQ(summary.events_impossible, impossible);
  EXPECT_EQ(summary.events_in_data,
            stats_.num_used() - stats_.num_uninformative() - impossible);
  if (options_.lambda_kl) {
    EXPECT_DOUBLE_EQ(summary.prior_strength, *options_.lambda_kl * summary.data_weight);
  } else {
    EXPECT_EQ(summary.prior_strength, options_.prior_strength);
  }
}

TEST_P(Objective, GradientMatchesFiniteDifferences) {
  const Tables at = midpoint(scenario_);
  Matrix g_cm, g_me;
  evaluate_objective(at, scenario_.prior, stats_, options_, &g_cm, &g_me);
  // Central differences of J over each supported entry x, the tables taken as free matrices
  // (rows need not sum to 1), with h = 1e-5 x. The truncation error (h^2 / 6) |J'''| is about
  // (h / x)^2 |g| = 1e-10 |g| for the log terms, up to a few hundred times more where a mixture
  // term's probability is small against x; rounding is below 4 eps |J| / h. A wrong gradient is
  // off by O(1) relative, so 1e-7 relative plus the rounding bound is both safe and sharp.
  const double j_value = direct_objective(at, scenario_.prior, events_, options_);
  constexpr double kEps = std::numeric_limits<double>::epsilon();
  auto check = [&](bool cm) {
    const Matrix& g = cm ? g_cm : g_me;
    const semantics::Support& support = cm ? at.cm_support : at.me_support;
    for (Eigen::Index i = 0; i < g.rows(); ++i) {
      for (Eigen::Index j = 0; j < g.cols(); ++j) {
        if (!support(i, j)) {
          EXPECT_EQ(g(i, j), 0.0);
          continue;
        }
        Tables plus = at, minus = at;
        const double x = cm ? at.w_cm(i, j) : at.w_me(i, j);
        const double h = 1e-5 * x;
        (cm ? plus.w_cm : plus.w_me)(i, j) += h;
        (cm ? minus.w_cm : minus.w_me)(i, j) -= h;
        // evaluate_objective checks row sums; the direct form does not need them.
        const double fd = (direct_objective(plus, scenario_.prior, events_, options_) -
                           direct_objective(minus, scenario_.prior, events_, options_)) /
                          (2.0 * h);
        EXPECT_NEAR(g(i, j), fd, 1e-7 * std::abs(fd) + 4.0 * kEps * std::abs(j_value) / h)
            << (cm ? "w_cm(" : "w_me(") << i << ", " << j << ")";
      }
    }
  };
  check(true);
  check(false);
}

TEST_P(Objective, AnchorIsZeroAtThePriorAndKlTimesStrengthElsewhere) {
  const ObjectiveValue at_prior = evaluate_objective(scenario_.prior, scenario_.prior, stats_,
                                                     options_);
  EXPECT_NEAR(at_prior.anchor, 0.0, 1e-12);
  DataSummary summary;
  const Tables at = midpoint(scenario_);
  const ObjectiveValue v =
      evaluate_objective(at, scenario_.prior, stats_, options_, nullptr, nullptr, &summary);
  EXPECT_NEAR(v.anchor, summary.prior_strength * semantics::distance(at, scenario_.prior).total_kl,
              1e-10 * v.anchor);
}

INSTANTIATE_TEST_SUITE_P(
    ShapesAndData, Objective,
    ::testing::Combine(::testing::ValuesIn(testing::scenario_names()),
                       ::testing::ValuesIn(data_kinds())),
    [](const auto& info) { return std::get<0>(info.param) + "_" + std::get<1>(info.param).name; });

TEST(ObjectiveData, EventsImpossibleUnderTheSupportAreCountedAndLeftOut) {
  // c0 leads only to m0: a report of m1 for c0 has probability 0 without the noise model.
  semantics::FmeaGraph g("sparse");
  auto m0 = g.mode("m0"), m1 = g.mode("m1");
  auto e0 = g.effect("e0", 1.0), e1 = g.effect("e1", 0.5);
  g.cause("c0").leads_to(m0, 1.0);
  g.cause("c1").leads_to(m0, 0.5).leads_to(m1, 0.5);
  m0.leads_to(e0, 0.5).leads_to(e1, 0.5);
  m1.leads_to(e0, 1.0);
  const Tables t = semantics::tables_from_graph(g);
  std::vector<Event> events(6);
  for (auto& e : events) e.cause = 0, e.mode = 1;
  events[0].mode = 0;      // possible
  events[1].effect = 1;    // c0 -> m1 -> e1: impossible twice over
  events[2].mode = -1;     // c0 -> ? -> e1 through m0: possible
  events[2].effect = 1;
  CalibrationOptions o;
  const EventStatistics stats = aggregate(events, t.schema, o.gating);
  DataSummary summary;
  const ObjectiveValue v = evaluate_objective(t, t, stats, o, nullptr, nullptr, &summary);
  EXPECT_EQ(summary.events_impossible, 4u);
  EXPECT_EQ(summary.events_in_data, 2u);
  EXPECT_TRUE(std::isfinite(v.total));
  // With the noise model a misreported mode explains them: none is impossible any more.
  o.mode_accuracy = 0.9;
  evaluate_objective(t, t, stats, o, nullptr, nullptr, &summary);
  EXPECT_EQ(summary.events_impossible, 0u);
  EXPECT_EQ(summary.events_in_data, 6u);
}

TEST(ObjectiveData, RejectsMismatchedInputs) {
  const Tables prior = testing::paper_misspecified();
  const Tables other = testing::random_tables(2, 2, 2, 1, 1.0);
  CalibrationOptions o;
  EventStatistics stats(prior.schema, o.gating);
  EXPECT_THROW(evaluate_objective(other, prior, stats, o), std::invalid_argument);
  EventStatistics wrong_gate(prior.schema, EventGating{0.2, false});
  EXPECT_THROW(evaluate_objective(prior, prior, wrong_gate, o), std::invalid_argument);
  o.prior_strength = -1.0;
  EXPECT_THROW(evaluate_objective(prior, prior, stats, o), std::invalid_argument);
}

}  // namespace
}  // namespace fmea::solvers
