#include "fmea/semantics/tables.hpp"

#include "test_graphs.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <limits>
#include <string>
#include <vector>

namespace fmea::semantics {
namespace {

using ::testing::HasSubstr;

class TablesOverShapes : public ::testing::TestWithParam<testing::Shape> {};

TEST_P(TablesOverShapes, FromGraphCopiesEveryLinkAndKeepsStructuralZeros) {
  const auto& shape = GetParam();
  const FmeaGraph g = testing::random_graph(shape.causes, shape.modes, shape.effects, 5, 0.4);
  const Tables t = tables_from_graph(g);
  ASSERT_EQ(t.num_causes(), shape.causes);
  ASSERT_EQ(t.num_modes(), shape.modes);
  ASSERT_EQ(t.num_effects(), shape.effects);
  EXPECT_EQ(t.schema.name, g.name());
  int links = 0;
  for (int c = 0; c < shape.causes; ++c) {
    EXPECT_EQ(t.schema.cause_ids[c], g.node(g.causes()[c]).id);
    EXPECT_EQ(t.schema.cause_labels[c], g.node(g.causes()[c]).label);
    for (int m = 0; m < shape.modes; ++m) {
      const auto p = g.link_p(g.causes()[c], g.modes()[m]);
      EXPECT_EQ(t.cm_support(c, m), p.has_value());
      EXPECT_EQ(t.w_cm(c, m), p.value_or(0.0));
      links += p.has_value();
    }
  }
  for (int m = 0; m < shape.modes; ++m) {
    EXPECT_EQ(t.schema.mode_ids[m], g.node(g.modes()[m]).id);
    EXPECT_EQ(t.schema.mode_labels[m], g.node(g.modes()[m]).label);
    for (int e = 0; e < shape.effects; ++e) {
      const auto p = g.link_p(g.modes()[m], g.effects()[e]);
      EXPECT_EQ(t.me_support(m, e), p.has_value());
      EXPECT_EQ(t.w_me(m, e), p.value_or(0.0));
      links += p.has_value();
    }
  }
  for (int e = 0; e < shape.effects; ++e) {
    EXPECT_EQ(t.schema.effect_ids[e], g.node(g.effects()[e]).id);
    EXPECT_EQ(t.schema.effect_labels[e], g.node(g.effects()[e]).label);
    EXPECT_EQ(t.severity[e], g.node(g.effects()[e]).severity);
  }
  EXPECT_EQ(static_cast<std::size_t>(links), g.num_links());
  EXPECT_EQ(t.check(), "");
  if (shape.causes >= 30) {
    EXPECT_GT(testing::count_structural_zeros(t), 100);
  }
}

TEST_P(TablesOverShapes, GraphFromTablesRoundTrips) {
  const auto& shape = GetParam();
  const FmeaGraph g = testing::random_graph(shape.causes, shape.modes, shape.effects, 8, 0.4);
  const Tables t = tables_from_graph(g);
  const FmeaGraph back = graph_from_tables(t);
  EXPECT_TRUE(back == g);
  const Tables again = tables_from_graph(back);
  EXPECT_EQ(again.schema, t.schema);
  EXPECT_EQ(again.w_cm, t.w_cm);
  EXPECT_EQ(again.w_me, t.w_me);
  EXPECT_EQ(again.severity, t.severity);
  EXPECT_EQ(again.cm_support, t.cm_support);
  EXPECT_EQ(again.me_support, t.me_support);
}

TEST_P(TablesOverShapes, CauseSeverityIsTheExpectedSeverity) {
  const Tables t = testing::shape_tables(GetParam());
  const Vector cs = t.cause_severity();
  ASSERT_EQ(cs.size(), t.num_causes());
  for (int c = 0; c < t.num_causes(); ++c) {
    double expected = 0.0;
    for (int m = 0; m < t.num_modes(); ++m) {
      for (int e = 0; e < t.num_effects(); ++e)
        expected += t.w_cm(c, m) * t.w_me(m, e) * t.severity[e];
    }
    EXPECT_NEAR(cs[c], expected, 1e-12);
  }
}

TEST_P(TablesOverShapes, UniformTablesAreUniformOverTheSupport) {
  const Tables t =
      testing::random_tables(GetParam().causes, GetParam().modes, GetParam().effects, 3, 0.4);
  const Tables u = uniform_tables(t);
  EXPECT_EQ(u.check(), "");
  EXPECT_EQ(u.cm_support, t.cm_support);
  EXPECT_EQ(u.me_support, t.me_support);
  EXPECT_EQ(u.severity, t.severity);
  for (int c = 0; c < t.num_causes(); ++c) {
    const double n = static_cast<double>(t.cm_support.row(c).count());
    for (int m = 0; m < t.num_modes(); ++m) {
      EXPECT_DOUBLE_EQ(u.w_cm(c, m), t.cm_support(c, m) ? 1.0 / n : 0.0);
    }
  }
  for (int m = 0; m < t.num_modes(); ++m) {
    const double n = static_cast<double>(t.me_support.row(m).count());
    for (int e = 0; e < t.num_effects(); ++e) {
      EXPECT_DOUBLE_EQ(u.w_me(m, e), t.me_support(m, e) ? 1.0 / n : 0.0);
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Shapes, TablesOverShapes, ::testing::ValuesIn(testing::test_shapes()),
                         [](const auto& info) { return info.param.name; });

// a -> {m1 0.6, m2 0.4, m3 0.0 (a supported zero)}, b -> m2; m* -> e1/e2.
FmeaGraph graph_with_supported_zero() {
  FmeaGraph g("zeros");
  auto m1 = g.mode("m1");
  auto m2 = g.mode("m2");
  auto m3 = g.mode("m3");
  auto e1 = g.effect("e1", 0.5, "First");
  auto e2 = g.effect("e2", 1.0);
  g.cause("a").leads_to(m1, 0.6).leads_to(m2, 0.4).leads_to(m3, 0.0);
  g.cause("b", "Bee").leads_to(m2, 1.0);
  m1.leads_to(e1, 1.0);
  m2.leads_to(e1, 0.25).leads_to(e2, 0.75);
  m3.leads_to(e2, 1.0);
  return g;
}

TEST(Tables, HandWrittenGraph) {
  const Tables t = tables_from_graph(graph_with_supported_zero());
  Matrix w_cm(2, 3);
  w_cm << 0.6, 0.4, 0.0, 0.0, 1.0, 0.0;
  Matrix w_me(3, 2);
  w_me << 1.0, 0.0, 0.25, 0.75, 0.0, 1.0;
  Support cm(2, 3);
  cm << true, true, true, false, true, false;
  Support me(3, 2);
  me << true, false, true, true, false, true;
  EXPECT_EQ(t.w_cm, w_cm);
  EXPECT_EQ(t.w_me, w_me);
  EXPECT_EQ(t.cm_support, cm);
  EXPECT_EQ(t.me_support, me);
  EXPECT_EQ(t.severity, (Vector(2) << 0.5, 1.0).finished());
  EXPECT_EQ(t.schema.cause_ids, (std::vector<std::string>{"a", "b"}));
  EXPECT_EQ(t.schema.cause_labels, (std::vector<std::string>{"", "Bee"}));
  EXPECT_EQ(t.schema.effect_labels, (std::vector<std::string>{"First", ""}));
  EXPECT_EQ(t.schema.mode_index("m3"), 2);
  EXPECT_EQ(t.schema.cause_index("b"), 1);
  EXPECT_EQ(t.schema.effect_index("e2"), 1);
  EXPECT_FALSE(t.schema.mode_index("a").has_value());
  EXPECT_FALSE(t.schema.cause_index("zzz").has_value());
  EXPECT_EQ(t.schema.num_causes(), 2);
  EXPECT_EQ(t.schema.num_modes(), 3);
  EXPECT_EQ(t.schema.num_effects(), 2);
  // a's expected severity: 0.6*0.5 + 0.4*(0.25*0.5 + 0.75*1.0) = 0.65; b's: 0.875.
  EXPECT_NEAR(t.cause_severity()[0], 0.65, 1e-15);
  EXPECT_NEAR(t.cause_severity()[1], 0.875, 1e-15);
}

TEST(Tables, SupportedZeroSurvivesTheRoundTrip) {
  const Tables t = tables_from_graph(graph_with_supported_zero());
  const FmeaGraph g = graph_from_tables(t);
  EXPECT_EQ(g.link_p(*g.find("a"), *g.find("m3")), 0.0);
  EXPECT_FALSE(g.link_p(*g.find("b"), *g.find("m1")).has_value());
  EXPECT_TRUE(g == graph_with_supported_zero());

  // An entry calibrated to 0 stays a link; one outside the support is dropped.
  Tables z = t;
  z.w_cm(0, 0) = 0.0;
  z.w_cm(0, 1) = 1.0;
  const FmeaGraph gz = graph_from_tables(z);
  EXPECT_EQ(gz.link_p(*gz.find("a"), *gz.find("m1")), 0.0);
  EXPECT_EQ(gz.num_links(), g.num_links());
  Tables outside = t;
  outside.cm_support(0, 2) = false;
  const FmeaGraph go = graph_from_tables(outside);
  EXPECT_EQ(go.num_links(), g.num_links() - 1);
  EXPECT_FALSE(go.link_p(*go.find("a"), *go.find("m3")).has_value());
}

TEST(Tables, FromGraphRejectsInvalidGraphs) {
  FmeaGraph g = graph_with_supported_zero();
  g.cause("idle");
  EXPECT_THROW(tables_from_graph(g), GraphError);
  EXPECT_THROW(tables_from_graph(FmeaGraph("empty")), GraphError);
}

TEST(Tables, CheckAcceptsValidTables) {
  const Tables t = tables_from_graph(graph_with_supported_zero());
  EXPECT_EQ(t.check(), "");
  Tables near = t;
  near.w_cm(0, 0) += 5e-7;
  EXPECT_EQ(near.check(), "");
  EXPECT_NE(near.check(1e-8), "");
}

TEST(Tables, CheckNamesEachProblem) {
  const Tables t = tables_from_graph(graph_with_supported_zero());
  struct Case {
    std::function<void(Tables&)> mutate;
    std::string expected;
  };
  const std::vector<Case> cases = {
      {[](Tables& x) { x.w_cm.conservativeResize(2, 2); }, "w_cm is 2x2, expected 2x3"},
      {[](Tables& x) { x.w_me.conservativeResize(3, 3); }, "w_me is 3x3, expected 3x2"},
      {[](Tables& x) { x.severity.conservativeResize(3); }, "severity has 3 entries, expected 2"},
      {[](Tables& x) { x.schema.effect_ids.push_back("e3"); }, "w_me is 3x2, expected 3x3"},
      {[](Tables& x) { x.cm_support.conservativeResize(1, 3); }, "support masks do not match"},
      {[](Tables& x) { x.me_support.conservativeResize(3, 1); }, "support masks do not match"},
      {[](Tables& x) {
         x.w_cm(0, 0) = -0.1;
         x.w_cm(0, 1) = 0.5;
         x.w_cm(0, 2) = 0.6;
       },
       "w_cm[a, m1] = -0.1 is not >= 0"},
      {[](Tables& x) { x.w_me(1, 0) = std::numeric_limits<double>::quiet_NaN(); },
       "w_me[m2, e1] = nan is not >= 0"},
      {[](Tables& x) {
         x.w_cm(1, 0) = 0.5;
         x.w_cm(1, 1) = 0.5;
       },
       "w_cm[b, m1] = 0.5 is outside the support (a structural zero)"},
      {[](Tables& x) { x.w_cm(0, 0) = 0.5; }, "w_cm row a sums to 0.9, expected 1"},
      {[](Tables& x) { x.w_me(2, 1) = 0.5; }, "w_me row m3 sums to 0.5, expected 1"},
      {[](Tables& x) { x.severity[1] = -2.0; }, "severity of e2 = -2 is not >= 0"},
      {[](Tables& x) { x.severity[0] = std::numeric_limits<double>::infinity(); },
       "severity of e1 = inf is not >= 0"},
  };
  for (const Case& c : cases) {
    Tables bad = t;
    c.mutate(bad);
    EXPECT_THAT(bad.check(), HasSubstr(c.expected));
  }
}

}  // namespace
}  // namespace fmea::semantics
