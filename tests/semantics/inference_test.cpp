#include "fmea/semantics/inference.hpp"

#include "test_graphs.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <malloc.h>
#include <atomic>
#include <cerrno>
#include <cstddef>
#include <cstdlib>
#include <sstream>
#include <string>
#include <vector>

// A counting allocator for this test binary: malloc and friends forward to glibc's own
// implementation and count the calls while `g_count_allocations` is set. Eigen allocates through
// std::malloc and operator new through malloc, so this sees every heap allocation, including
// those inside the (statically linked) semantics library.
//
// Not under AddressSanitizer (`make sanitize`): ASan owns malloc, and its start-up calls malloc
// before this file's globals exist (the binary crashed before main). There the counter is left
// out and the tests that need it are skipped, saying so.
#if defined(__SANITIZE_ADDRESS__)
#define FMEA_COUNT_ALLOCATIONS 0
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define FMEA_COUNT_ALLOCATIONS 0
#endif
#endif
#ifndef FMEA_COUNT_ALLOCATIONS
#define FMEA_COUNT_ALLOCATIONS 1
#endif
#define SKIP_UNLESS_COUNTING_ALLOCATIONS()                                              \
  if (!FMEA_COUNT_ALLOCATIONS) GTEST_SKIP() << "the allocation counter replaces malloc, " \
                                               "which AddressSanitizer owns in this build"

namespace {
std::atomic<bool> g_count_allocations{false};
std::atomic<long> g_allocations{0};
[[maybe_unused]] void count_one() {
  if (g_count_allocations.load(std::memory_order_relaxed)) {
    g_allocations.fetch_add(1, std::memory_order_relaxed);
  }
}
}  // namespace

#if FMEA_COUNT_ALLOCATIONS
extern "C" {
void* __libc_malloc(std::size_t size);
void* __libc_calloc(std::size_t n, std::size_t size);
void* __libc_realloc(void* p, std::size_t size);
void* __libc_memalign(std::size_t alignment, std::size_t size);

void* malloc(std::size_t size) noexcept {
  count_one();
  return __libc_malloc(size);
}
void* calloc(std::size_t n, std::size_t size) noexcept {
  count_one();
  return __libc_calloc(n, size);
}
void* realloc(void* p, std::size_t size) noexcept {
  count_one();
  return __libc_realloc(p, size);
}
void* memalign(std::size_t alignment, std::size_t size) noexcept {
  count_one();
  return __libc_memalign(alignment, size);
}
void* aligned_alloc(std::size_t alignment, std::size_t size) noexcept {
  count_one();
  return __libc_memalign(alignment, size);
}
int posix_memalign(void** out, std::size_t alignment, std::size_t size) noexcept {
  count_one();
  void* p = __libc_memalign(alignment, size);
  if (p == nullptr) return ENOMEM;
  *out = p;
  return 0;
}
}
#endif  // FMEA_COUNT_ALLOCATIONS

namespace fmea::semantics {
namespace {

using ::testing::HasSubstr;

// Heap allocations made by f().
template <typename F>
long allocations_in(F&& f) {
  g_allocations.store(0);
  g_count_allocations.store(true);
  f();
  g_count_allocations.store(false);
  return g_allocations.load();
}

class InferenceOverShapes : public ::testing::TestWithParam<testing::Shape> {
 protected:
  void SetUp() override {
    tables_ = testing::shape_tables(GetParam());
    beliefs_ = testing::random_beliefs(7, tables_.num_causes(), 11);
    prior_ = testing::random_prior(tables_.num_causes(), 12);
  }
  Tables tables_;
  Matrix beliefs_;
  Vector prior_;
};

TEST_P(InferenceOverShapes, ForwardMatchesNaiveLoops) {
  const Tables& t = tables_;
  const Beliefs b = forward(t, beliefs_);
  ASSERT_EQ(b.mode_belief.rows(), beliefs_.rows());
  ASSERT_EQ(b.mode_belief.cols(), t.num_modes());
  ASSERT_EQ(b.effect_belief.cols(), t.num_effects());
  ASSERT_EQ(b.risk.size(), beliefs_.rows());
  for (Eigen::Index r = 0; r < beliefs_.rows(); ++r) {
    std::vector<double> pm(t.num_modes(), 0.0), pe(t.num_effects(), 0.0);
    for (int c = 0; c < t.num_causes(); ++c) {
      for (int m = 0; m < t.num_modes(); ++m) pm[m] += beliefs_(r, c) * t.w_cm(c, m);
    }
    for (int m = 0; m < t.num_modes(); ++m) {
      for (int e = 0; e < t.num_effects(); ++e) pe[e] += pm[m] * t.w_me(m, e);
    }
    double risk = 0.0, mass = 0.0;
    for (int e = 0; e < t.num_effects(); ++e) {
      risk += pe[e] * t.severity[e];
      mass += pe[e];
    }
    for (int m = 0; m < t.num_modes(); ++m) EXPECT_NEAR(b.mode_belief(r, m), pm[m], 1e-14);
    for (int e = 0; e < t.num_effects(); ++e) EXPECT_NEAR(b.effect_belief(r, e), pe[e], 1e-14);
    EXPECT_NEAR(b.risk[r], risk, 1e-14);
    // Beliefs stay distributions.
    EXPECT_NEAR(b.mode_belief.row(r).sum(), 1.0, 1e-9);
    EXPECT_NEAR(mass, 1.0, 1e-9);
  }
  // A point mass on cause c gives row c of the tables (row 0 of the batch is on the last cause).
  const int last = t.num_causes() - 1;
  for (int m = 0; m < t.num_modes(); ++m) EXPECT_NEAR(b.mode_belief(0, m), t.w_cm(last, m), 1e-15);
  EXPECT_NEAR(b.risk[0], t.cause_severity()[last], 1e-14);
}

TEST_P(InferenceOverShapes, PropagatorEqualsForward) {
  const Propagator prop(tables_);
  const Beliefs expected = forward(tables_, beliefs_);
  const Beliefs got = prop.propagate(beliefs_);
  EXPECT_TRUE(got.mode_belief.isApprox(expected.mode_belief, 1e-13));
  EXPECT_TRUE(got.effect_belief.isApprox(expected.effect_belief, 1e-13));
  EXPECT_TRUE(got.risk.isApprox(expected.risk, 1e-13));
  Beliefs into;
  prop.propagate(beliefs_, &into);
  EXPECT_EQ(into.mode_belief, got.mode_belief);
  EXPECT_EQ(into.effect_belief, got.effect_belief);
  EXPECT_EQ(into.risk, got.risk);
  Vector risk;
  prop.risk(beliefs_, &risk);
  EXPECT_TRUE(risk.isApprox(expected.risk, 1e-13));
  EXPECT_TRUE(prop.w_cm() == tables_.w_cm);
  EXPECT_TRUE(prop.w_ce().isApprox(tables_.w_cm * tables_.w_me, 1e-14));
  EXPECT_TRUE(prop.cause_risk().isApprox(tables_.cause_severity(), 1e-14));
  // Different batch sizes through the same output.
  const Matrix one = beliefs_.topRows(1);
  prop.propagate(one, &into);
  EXPECT_EQ(into.risk.size(), 1);
  EXPECT_NEAR(into.risk[0], expected.risk[0], 1e-14);
}

TEST_P(InferenceOverShapes, PropagateIntoPresizedBeliefsAllocatesNothing) {
  SKIP_UNLESS_COUNTING_ALLOCATIONS();
  const Propagator prop(tables_);
  for (int batch : {1, 3, 64, 1024, 8192}) {
    SCOPED_TRACE("batch " + std::to_string(batch));
    const Matrix cause_belief = testing::random_beliefs(batch, tables_.num_causes(), 40);
    Beliefs out;
    prop.propagate(cause_belief, &out);  // sizes `out`
    Vector risk;
    prop.risk(cause_belief, &risk);
    const long n = allocations_in([&] {
      for (int i = 0; i < 5; ++i) {
        prop.propagate(cause_belief, &out);
        prop.risk(cause_belief, &risk);
      }
    });
    EXPECT_EQ(n, 0);
    EXPECT_TRUE(out.risk.isApprox(forward(tables_, cause_belief).risk, 1e-12));
  }
}

// The counter is live: known allocating calls are seen.
TEST(InferenceAllocations, CounterSeesAllocations) {
  SKIP_UNLESS_COUNTING_ALLOCATIONS();
  const Tables t = testing::shape_tables(testing::test_shapes()[1]);
  const Propagator prop(t);
  const Matrix cause_belief = testing::random_beliefs(16, t.num_causes(), 1);
  volatile double sink = 0.0;
  EXPECT_GT(allocations_in([&] {
              Matrix m = Matrix::Constant(40, 40, 2.0);
              sink = m.sum();
            }),
            0);
  EXPECT_GT(allocations_in([] {
              int* volatile p = new int(3);
              delete p;
            }),
            0);
  EXPECT_EQ(sink, 3200.0);
  // Propagating into an empty Beliefs must size it.
  Beliefs empty;
  EXPECT_GE(allocations_in([&] { prop.propagate(cause_belief, &empty); }), 3);
  // So does the convenience overload and the one-shot forward().
  EXPECT_GT(allocations_in([&] { (void)prop.propagate(cause_belief); }), 0);
  EXPECT_GT(allocations_in([&] { (void)forward(t, cause_belief); }), 0);
}

// Brute-force Bayes: the joint P(c, m, e) = prior_c w_cm[c,m] w_me[m,e], marginalised by hand.
struct Joint {
  explicit Joint(const Tables& t, const Vector& prior) : t_(t), prior_(prior) {}
  double at(int c, int m, int e) const { return prior_[c] * t_.w_cm(c, m) * t_.w_me(m, e); }
  const Tables& t_;
  const Vector& prior_;
};

TEST_P(InferenceOverShapes, DiagnosisIsBayesRule) {
  const Tables& t = tables_;
  const Joint joint(t, prior_);
  int checked = 0;
  for (int m = 0; m < t.num_modes(); ++m) {
    std::vector<double> num(t.num_causes(), 0.0);
    double evidence = 0.0;
    for (int c = 0; c < t.num_causes(); ++c) {
      for (int e = 0; e < t.num_effects(); ++e) num[c] += joint.at(c, m, e);
      evidence += num[c];
    }
    const Posterior p = cause_given_mode(t, prior_, m);
    EXPECT_NEAR(p.evidence, evidence, 1e-12);
    ASSERT_EQ(p.ok, evidence > 0.0);
    if (!p.ok) continue;
    ++checked;
    ASSERT_EQ(p.posterior.size(), t.num_causes());
    for (int c = 0; c < t.num_causes(); ++c) EXPECT_NEAR(p.posterior[c], num[c] / evidence, 1e-12);
  }
  for (int e = 0; e < t.num_effects(); ++e) {
    std::vector<double> cause_num(t.num_causes(), 0.0), mode_num(t.num_modes(), 0.0);
    double evidence = 0.0;
    for (int c = 0; c < t.num_causes(); ++c) {
      for (int m = 0; m < t.num_modes(); ++m) {
        cause_num[c] += joint.at(c, m, e);
        mode_num[m] += joint.at(c, m, e);
        evidence += joint.at(c, m, e);
      }
    }
    const Posterior pc = cause_given_effect(t, prior_, e);
    const Posterior pm = mode_given_effect(t, prior_, e);
    EXPECT_NEAR(pc.evidence, evidence, 1e-12);
    EXPECT_NEAR(pm.evidence, evidence, 1e-12);
    ASSERT_EQ(pc.ok, evidence > 0.0);
    ASSERT_EQ(pm.ok, evidence > 0.0);
    if (!pc.ok) continue;
    ++checked;
    for (int c = 0; c < t.num_causes(); ++c) {
      EXPECT_NEAR(pc.posterior[c], cause_num[c] / evidence, 1e-12);
    }
    for (int m = 0; m < t.num_modes(); ++m) {
      EXPECT_NEAR(pm.posterior[m], mode_num[m] / evidence, 1e-12);
    }
    EXPECT_NEAR(pc.posterior.sum(), 1.0, 1e-12);
    EXPECT_NEAR(pm.posterior.sum(), 1.0, 1e-12);
  }
  EXPECT_GT(checked, 0);
}

TEST(Inference, ZeroEvidenceIsNotOk) {
  // c0 -> m0 only, c1 -> m1 only; m0 -> e0 only, m1 -> e1 only.
  FmeaGraph g("split");
  auto m0 = g.mode("m0");
  auto m1 = g.mode("m1");
  g.cause("c0").leads_to(m0, 1.0);
  g.cause("c1").leads_to(m1, 1.0);
  m0.leads_to(g.effect("e0", 1.0), 1.0);
  m1.leads_to(g.effect("e1", 0.5), 1.0);
  const Tables t = tables_from_graph(g);
  const Vector prior = (Vector(2) << 1.0, 0.0).finished();
  for (const Posterior& p : {cause_given_mode(t, prior, 1), cause_given_effect(t, prior, 1),
                             mode_given_effect(t, prior, 1)}) {
    EXPECT_FALSE(p.ok);
    EXPECT_EQ(p.posterior.size(), 0);
    EXPECT_EQ(p.evidence, 0.0);
  }
  // The possible observation is fine and certain.
  const Posterior p = cause_given_effect(t, prior, 0);
  ASSERT_TRUE(p.ok);
  EXPECT_EQ(p.evidence, 1.0);
  EXPECT_EQ(p.posterior, (Vector(2) << 1.0, 0.0).finished());
}

TEST(Inference, DiagnosisOnThePaperTables) {
  // P(c | collision) under a uniform prior over the paper-true tables: column "Collision" of
  // Table VII(b) normalised: 0.15, 0.10, 0.70, 0.10, 0.05, 0.05 over 1.15.
  const Tables t = tables_from_graph(load_preset("paper-true"));
  const Vector uniform = Vector::Constant(6, 1.0 / 6.0);
  const Posterior p = cause_given_mode(t, uniform, *t.schema.mode_index("collision"));
  ASSERT_TRUE(p.ok);
  const double col[] = {0.15, 0.10, 0.70, 0.10, 0.05, 0.05};
  for (int c = 0; c < 6; ++c) EXPECT_NEAR(p.posterior[c], col[c] / 1.15, 1e-12);
  EXPECT_NEAR(p.evidence, 1.15 / 6.0, 1e-12);
}

TEST_P(InferenceOverShapes, AttributionSharesSumToOneAndContributionsToRisk) {
  const Tables& t = tables_;
  for (Eigen::Index r = 0; r < beliefs_.rows(); ++r) {
    const Vector b = beliefs_.row(r).transpose();
    const auto paths = attribute_risk(t, b);
    const double risk = forward(t, beliefs_.row(r)).risk[0];
    double share = 0.0, contribution = 0.0, probability = 0.0;
    int expected_paths = 0;
    for (int c = 0; c < t.num_causes(); ++c) {
      for (int m = 0; m < t.num_modes(); ++m) {
        for (int e = 0; e < t.num_effects(); ++e) {
          expected_paths += b[c] * t.w_cm(c, m) * t.w_me(m, e) > 0.0;
        }
      }
    }
    ASSERT_EQ(static_cast<int>(paths.size()), expected_paths);
    for (std::size_t i = 0; i < paths.size(); ++i) {
      const auto& a = paths[i];
      const double prob = b[a.cause] * t.w_cm(a.cause, a.mode) * t.w_me(a.mode, a.effect);
      EXPECT_NEAR(a.probability, prob, 1e-15);
      EXPECT_NEAR(a.contribution, prob * t.severity[a.effect], 1e-15);
      EXPECT_NEAR(a.share, a.contribution / risk, 1e-12);
      if (i > 0) {
        EXPECT_GE(paths[i - 1].contribution, a.contribution);
      }
      share += a.share;
      contribution += a.contribution;
      probability += a.probability;
    }
    EXPECT_NEAR(share, 1.0, 1e-12);
    EXPECT_NEAR(contribution, risk, 1e-12);
    EXPECT_NEAR(probability, 1.0, 1e-9);
  }
}

TEST(Inference, AttributionWithZeroRiskHasZeroShares) {
  FmeaGraph g("harmless");
  auto m = g.mode("m");
  g.cause("c").leads_to(m, 1.0);
  m.leads_to(g.effect("e", 0.0), 1.0);
  const auto paths = attribute_risk(tables_from_graph(g), Vector::Ones(1));
  ASSERT_EQ(paths.size(), 1u);
  EXPECT_EQ(paths[0].probability, 1.0);
  EXPECT_EQ(paths[0].contribution, 0.0);
  EXPECT_EQ(paths[0].share, 0.0);
}

TEST_P(InferenceOverShapes, RiskGradientMatchesFiniteDifferences) {
  const Tables& t = tables_;
  const RiskGradient g = risk_gradient(t, beliefs_);
  ASSERT_EQ(g.d_w_cm.rows(), t.num_causes());
  ASSERT_EQ(g.d_w_cm.cols(), t.num_modes());
  ASSERT_EQ(g.d_w_me.rows(), t.num_modes());
  ASSERT_EQ(g.d_w_me.cols(), t.num_effects());
  // Total risk of the batch with the tables as free matrices (no renormalisation).
  auto total_risk = [&](const Tables& x) {
    double sum = 0.0;
    for (Eigen::Index r = 0; r < beliefs_.rows(); ++r) {
      for (int c = 0; c < x.num_causes(); ++c) {
        for (int m = 0; m < x.num_modes(); ++m) {
          for (int e = 0; e < x.num_effects(); ++e) {
            sum += beliefs_(r, c) * x.w_cm(c, m) * x.w_me(m, e) * x.severity[e];
          }
        }
      }
    }
    return sum;
  };
  const double h = 1e-5;
  Tables x = t;
  for (int c = 0; c < t.num_causes(); ++c) {
    for (int m = 0; m < t.num_modes(); ++m) {
      x.w_cm(c, m) = t.w_cm(c, m) + h;
      const double up = total_risk(x);
      x.w_cm(c, m) = t.w_cm(c, m) - h;
      const double down = total_risk(x);
      x.w_cm(c, m) = t.w_cm(c, m);
      EXPECT_NEAR(g.d_w_cm(c, m), (up - down) / (2 * h), 1e-7) << "w_cm " << c << "," << m;
    }
  }
  for (int m = 0; m < t.num_modes(); ++m) {
    for (int e = 0; e < t.num_effects(); ++e) {
      x.w_me(m, e) = t.w_me(m, e) + h;
      const double up = total_risk(x);
      x.w_me(m, e) = t.w_me(m, e) - h;
      const double down = total_risk(x);
      x.w_me(m, e) = t.w_me(m, e);
      EXPECT_NEAR(g.d_w_me(m, e), (up - down) / (2 * h), 1e-7) << "w_me " << m << "," << e;
    }
  }
}

TEST_P(InferenceOverShapes, FmeaRankingIsSortedSeverityTimesOccurrence) {
  const Tables& t = tables_;
  for (const Vector* prior :
       {static_cast<const Vector*>(nullptr), static_cast<const Vector*>(&prior_)}) {
    const auto rows = fmea_ranking(t, prior);
    int expected_rows = 0;
    for (int c = 0; c < t.num_causes(); ++c) {
      for (int m = 0; m < t.num_modes(); ++m) {
        for (int e = 0; e < t.num_effects(); ++e) {
          const double pc = prior ? (*prior)[c] : 1.0;
          expected_rows += pc * t.w_cm(c, m) * t.w_me(m, e) > 0.0;
        }
      }
    }
    ASSERT_EQ(static_cast<int>(rows.size()), expected_rows);
    for (std::size_t i = 0; i < rows.size(); ++i) {
      const FmeaRow& r = rows[i];
      const double pc = prior ? (*prior)[r.cause] : 1.0;
      EXPECT_EQ(r.severity, t.severity[r.effect]);
      EXPECT_NEAR(r.occurrence, pc * t.w_cm(r.cause, r.mode) * t.w_me(r.mode, r.effect), 1e-15);
      EXPECT_GT(r.occurrence, 0.0);
      EXPECT_DOUBLE_EQ(r.criticality, r.severity * r.occurrence);
      if (i > 0) {
        EXPECT_GE(rows[i - 1].criticality, r.criticality);
      }
    }
    // Without a prior the occurrences of a cause's chains sum to 1.
    if (!prior) {
      std::vector<double> per_cause(t.num_causes(), 0.0);
      for (const auto& r : rows) per_cause[r.cause] += r.occurrence;
      for (double s : per_cause) EXPECT_NEAR(s, 1.0, 1e-9);
    }
  }
}

TEST(Inference, FmeaRankingOnThePaperTables) {
  // The top chain of paper-true: obstacle_dense_corridor -> collision -> damage, O = 0.7 * 0.55.
  const Tables t = tables_from_graph(load_preset("paper-true"));
  const auto rows = fmea_ranking(t);
  ASSERT_FALSE(rows.empty());
  EXPECT_EQ(t.schema.cause_ids[rows[0].cause], "obstacle_dense_corridor");
  EXPECT_EQ(t.schema.mode_ids[rows[0].mode], "collision");
  EXPECT_EQ(t.schema.effect_ids[rows[0].effect], "damage");
  EXPECT_NEAR(rows[0].occurrence, 0.385, 1e-12);
  EXPECT_NEAR(rows[0].criticality, 0.385, 1e-12);
  EXPECT_EQ(rows.size(), 6u * 5u * 4u);
}

INSTANTIATE_TEST_SUITE_P(Shapes, InferenceOverShapes, ::testing::ValuesIn(testing::test_shapes()),
                         [](const auto& info) { return info.param.name; });

TEST(Inference, FormatTablesAndRanking) {
  const Tables t = tables_from_graph(load_preset("paper-true"));
  const std::string tables = format_tables(t);
  for (const auto& id : t.schema.cause_ids) EXPECT_THAT(tables, HasSubstr(id));
  for (const auto& id : t.schema.mode_ids) EXPECT_THAT(tables, HasSubstr(id));
  for (const auto& id : t.schema.effect_ids) EXPECT_THAT(tables, HasSubstr(id));
  EXPECT_THAT(tables, HasSubstr("P(M|C)"));
  EXPECT_THAT(tables, HasSubstr("P(E|M)"));
  EXPECT_THAT(tables, HasSubstr("0.700"));
  EXPECT_THAT(tables, HasSubstr("0.605"));  // E[severity | obstacle_dense_corridor] = 0.605425

  const auto rows = fmea_ranking(t);
  const std::string ranking = format_ranking(t, rows, 5);
  std::istringstream in(ranking);
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  ASSERT_EQ(lines.size(), 7u) << ranking;  // header, 5 rows, "... more"
  EXPECT_THAT(lines[1], HasSubstr("obstacle_dense_corridor"));
  EXPECT_THAT(lines[1], HasSubstr("0.3850"));
  EXPECT_THAT(lines[6], HasSubstr("... 115 more chains"));
  // Aligned: every row line has the same length as the others.
  for (std::size_t i = 2; i < 6; ++i) EXPECT_EQ(lines[i].size(), lines[1].size()) << ranking;

  // A ranking of larger tables, and a precision that would make a column 2^64 wide, are refused
  // (issue 30: they read out of range and hung).
  const Tables two = testing::random_tables(2, 2, 2, 3);
  EXPECT_THAT([&] { format_ranking(two, rows); },
              ::testing::ThrowsMessage<std::invalid_argument>(HasSubstr("expected indices of these tables")));
  EXPECT_THROW(format_tables(t, -4), std::invalid_argument);
  EXPECT_THROW(format_tables(t, 18), std::invalid_argument);
  EXPECT_NO_THROW(format_tables(t, 17));
}

}  // namespace
}  // namespace fmea::semantics
