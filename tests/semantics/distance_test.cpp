#include "fmea/semantics/distance.hpp"

#include "fmea/semantics/corruption.hpp"
#include "test_graphs.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>

namespace fmea::semantics {
namespace {

class DistanceOverShapes : public ::testing::TestWithParam<testing::Shape> {};

TEST_P(DistanceOverShapes, IdenticalTablesAreAtZero) {
  const Tables t = testing::shape_tables(GetParam());
  const TableDistance d = distance(t, t);
  ASSERT_EQ(d.cm.l1.size(), t.num_causes());
  ASSERT_EQ(d.me.l1.size(), t.num_modes());
  EXPECT_EQ(d.cm.l1.cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ(d.cm.max_abs.cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ(d.cm.kl.cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ(d.me.l1.cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ(d.me.max_abs.cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ(d.me.kl.cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ(d.severity_max_abs, 0.0);
  EXPECT_EQ(d.max_abs, 0.0);
  EXPECT_EQ(d.total_kl, 0.0);
}

TEST_P(DistanceOverShapes, MatchesEntryWiseDefinitions) {
  const Tables a = testing::shape_tables(GetParam());
  CorruptionOptions o;
  o.seed = 4;
  o.flip_rows = 2;
  const Tables b = corrupt(a, CorruptionKind::kJoint, o).tables;
  const TableDistance d = distance(a, b);
  double max_abs = 0.0, total_kl = 0.0;
  auto check = [&](const Matrix& x, const Matrix& y, const RowDistances& rd) {
    ASSERT_EQ(rd.l1.size(), x.rows());
    for (int r = 0; r < x.rows(); ++r) {
      double l1 = 0.0, mx = 0.0, kl = 0.0;
      for (int c = 0; c < x.cols(); ++c) {
        const double diff = std::abs(x(r, c) - y(r, c));
        l1 += diff;
        mx = std::max(mx, diff);
        if (x(r, c) > 0.0) {
          kl += y(r, c) > 0.0 ? x(r, c) * std::log(x(r, c) / y(r, c))
                              : std::numeric_limits<double>::infinity();
        }
      }
      EXPECT_NEAR(rd.l1[r], l1, 1e-14);
      EXPECT_EQ(rd.max_abs[r], mx);
      if (std::isinf(kl)) {
        EXPECT_TRUE(std::isinf(rd.kl[r]));
      } else {
        EXPECT_NEAR(rd.kl[r], kl, 1e-12);
        EXPECT_GE(rd.kl[r], -1e-15);  // Gibbs' inequality
      }
      max_abs = std::max(max_abs, mx);
      total_kl += kl;
    }
  };
  check(a.w_cm, b.w_cm, d.cm);
  check(a.w_me, b.w_me, d.me);
  EXPECT_EQ(d.max_abs, max_abs);
  EXPECT_GT(d.max_abs, 0.0);
  if (std::isinf(total_kl)) {
    EXPECT_TRUE(std::isinf(d.total_kl));
  } else {
    EXPECT_NEAR(d.total_kl, total_kl, 1e-10);
  }
  EXPECT_EQ(d.severity_max_abs, (a.severity - b.severity).cwiseAbs().maxCoeff());
  EXPECT_GT(d.severity_max_abs, 0.0);
  // L1 and max-abs are symmetric.
  const TableDistance back = distance(b, a);
  EXPECT_EQ(back.cm.l1, d.cm.l1);
  EXPECT_EQ(back.me.max_abs, d.me.max_abs);
  EXPECT_EQ(back.max_abs, d.max_abs);
}

INSTANTIATE_TEST_SUITE_P(Shapes, DistanceOverShapes, ::testing::ValuesIn(testing::test_shapes()),
                         [](const auto& info) { return info.param.name; });

TEST(Distance, HandComputedRows) {
  Matrix a(2, 2), b(2, 2);
  a << 0.5, 0.5,  //
      1.0, 0.0;
  b << 0.25, 0.75,  //
      0.5, 0.5;
  const RowDistances d = row_distances(a, b);
  EXPECT_DOUBLE_EQ(d.l1[0], 0.5);
  EXPECT_DOUBLE_EQ(d.l1[1], 1.0);
  EXPECT_DOUBLE_EQ(d.max_abs[0], 0.25);
  EXPECT_DOUBLE_EQ(d.max_abs[1], 0.5);
  // 0.5 ln(0.5/0.25) + 0.5 ln(0.5/0.75) = 0.5 ln(4/3); 1 ln(1/0.5) + 0 = ln 2.
  EXPECT_NEAR(d.kl[0], 0.5 * std::log(4.0 / 3.0), 1e-15);
  EXPECT_NEAR(d.kl[1], std::log(2.0), 1e-15);
}

TEST(Distance, KlIsInfiniteWhereTheSupportDiffers) {
  Matrix a(2, 3), b(2, 3);
  a << 0.5, 0.5, 0.0,  //
      0.2, 0.3, 0.5;
  b << 0.5, 0.0, 0.5,  //
      0.2, 0.3, 0.5;
  const RowDistances d = row_distances(a, b);
  EXPECT_TRUE(std::isinf(d.kl[0]));
  EXPECT_GT(d.kl[0], 0.0);
  EXPECT_EQ(d.kl[1], 0.0);
  EXPECT_DOUBLE_EQ(d.l1[0], 1.0);
  // Where a is zero and b is not, the term is 0 log 0 = 0: finite.
  Matrix c(1, 2), e(1, 2);
  c << 1.0, 0.0;
  e << 0.5, 0.5;
  EXPECT_NEAR(row_distances(c, e).kl[0], std::log(2.0), 1e-15);
  EXPECT_TRUE(std::isinf(row_distances(e, c).kl[0]));

  // Through distance(): a row permutation moving a structural zero makes the total infinite.
  FmeaGraph g("support");
  auto m1 = g.mode("m1");
  auto m2 = g.mode("m2");
  g.cause("c1").leads_to(m1, 1.0);
  g.cause("c2").leads_to(m1, 0.5).leads_to(m2, 0.5);
  m1.leads_to(g.effect("e", 1.0), 1.0);
  m2.leads_to(g.effect("e"), 1.0);
  const Tables t = tables_from_graph(g);
  const Tables swapped = corrupt(t, CorruptionKind::kRowPerm, CorruptionOptions()).tables;
  const TableDistance td = distance(t, swapped);
  EXPECT_NEAR(td.cm.kl[0], std::log(2.0), 1e-15);  // (1, 0) vs (0.5, 0.5)
  EXPECT_TRUE(std::isinf(td.cm.kl[1]));            // (0.5, 0.5) vs (1, 0)
  EXPECT_TRUE(std::isinf(td.total_kl));
  EXPECT_DOUBLE_EQ(td.max_abs, 0.5);
  EXPECT_EQ(td.me.kl.sum(), 0.0);
}

}  // namespace
}  // namespace fmea::semantics
