#include "fmea/semantics/graph.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

namespace fmea::semantics {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;

// what() of the GraphError `f` throws; a test failure if it throws nothing or something else.
std::string graph_error(const std::function<void()>& f) {
  try {
    f();
  } catch (const GraphError& e) {
    EXPECT_FALSE(e.problems().empty());
    return e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "expected GraphError, got: " << e.what();
    return "";
  }
  ADD_FAILURE() << "expected GraphError, nothing was thrown";
  return "";
}

// True if `msg` contains "cycle: x -> y -> ... -> x" for some rotation of `cycle`.
bool names_cycle(const std::string& msg, const std::vector<std::string>& cycle) {
  for (std::size_t start = 0; start < cycle.size(); ++start) {
    std::string text = "cycle: ";
    for (std::size_t i = 0; i < cycle.size(); ++i)
      text += cycle[(start + i) % cycle.size()] + " -> ";
    text += cycle[start] + " (";
    if (msg.find(text) != std::string::npos) return true;
  }
  return false;
}

// cause a -> {m1 0.6, m2 0.4}; m1 -> e1; m2 -> {e1 0.5, e2 0.5}.
FmeaGraph small_graph() {
  FmeaGraph g("small");
  auto m1 = g.mode("m1");
  auto m2 = g.mode("m2");
  auto e1 = g.effect("e1", 0.2);
  auto e2 = g.effect("e2", 1.0, "Damage");
  g.cause("a", "Cause A").leads_to(m1, 0.6).leads_to(m2, 0.4);
  m1.leads_to(e1, 1.0);
  m2.leads_to(e1, 0.5).leads_to(e2, 0.5);
  return g;
}

TEST(Graph, ValidIds) {
  EXPECT_TRUE(is_valid_id("a"));
  EXPECT_TRUE(is_valid_id("slippery_terrain"));
  EXPECT_TRUE(is_valid_id("m0_x9"));
  EXPECT_FALSE(is_valid_id(""));
  EXPECT_FALSE(is_valid_id("Slip"));
  EXPECT_FALSE(is_valid_id("0slip"));
  EXPECT_FALSE(is_valid_id("_slip"));
  EXPECT_FALSE(is_valid_id("slip-2"));
  EXPECT_FALSE(is_valid_id("slip terrain"));
  EXPECT_FALSE(is_valid_id("sliP"));
  EXPECT_FALSE(is_valid_id("sl\xc3\xa9"));
}

TEST(Graph, KindNames) {
  EXPECT_EQ(to_string(NodeKind::kCause), "cause");
  EXPECT_EQ(to_string(NodeKind::kMode), "mode");
  EXPECT_EQ(to_string(NodeKind::kEffect), "effect");
}

TEST(Graph, BuilderDeclaresNodesInOrderWithLinks) {
  const FmeaGraph g = small_graph();
  EXPECT_NO_THROW(g.validate());
  ASSERT_EQ(g.causes().size(), 1u);
  ASSERT_EQ(g.modes().size(), 2u);
  ASSERT_EQ(g.effects().size(), 2u);
  EXPECT_EQ(g.node(g.modes()[0]).id, "m1");
  EXPECT_EQ(g.node(g.modes()[1]).id, "m2");
  EXPECT_EQ(g.node(g.causes()[0]).label, "Cause A");
  EXPECT_EQ(g.node(g.causes()[0]).kind, NodeKind::kCause);
  EXPECT_EQ(g.node(g.effects()[1]).kind, NodeKind::kEffect);
  EXPECT_EQ(g.node(g.effects()[1]).severity, 1.0);
  EXPECT_EQ(g.node(g.effects()[1]).label, "Damage");
  EXPECT_EQ(g.node(g.effects()[0]).label, "");
  EXPECT_EQ(g.num_links(), 5u);
  const Vertex a = *g.find("a");
  EXPECT_EQ(g.link_p(a, *g.find("m1")), 0.6);
  EXPECT_EQ(g.link_p(a, *g.find("m2")), 0.4);
  EXPECT_EQ(g.link_p(*g.find("m1"), *g.find("e1")), 1.0);
  // An absent link is a structural zero, not a zero link.
  EXPECT_FALSE(g.link_p(*g.find("m1"), *g.find("e2")).has_value());
  EXPECT_FALSE(g.link_p(*g.find("e1"), a).has_value());
  EXPECT_FALSE(g.find("nope").has_value());
  EXPECT_EQ(g.name(), "small");
}

TEST(Graph, BuilderIsGetOrCreate) {
  FmeaGraph g("g");
  auto slip1 = g.mode("slip");
  auto slip2 = g.mode("slip", "Slip");
  EXPECT_EQ(slip1.vertex(), slip2.vertex());
  EXPECT_EQ(g.modes().size(), 1u);
  EXPECT_EQ(g.node(slip1.vertex()).label, "Slip");
  // An empty label keeps the old one.
  g.mode("slip");
  EXPECT_EQ(g.node(slip1.vertex()).label, "Slip");
  EXPECT_EQ(slip2.id(), "slip");

  auto d1 = g.effect("delay", 0.2);
  auto d2 = g.effect("delay");
  EXPECT_EQ(d1.vertex(), d2.vertex());
  EXPECT_EQ(g.node(d1.vertex()).severity, 0.2);
  g.effect("delay", 0.7);
  EXPECT_EQ(g.node(d1.vertex()).severity, 0.7);
  EXPECT_EQ(g.effects().size(), 1u);

  auto c1 = g.cause("wet");
  auto c2 = g.cause("wet");
  EXPECT_EQ(c1.vertex(), c2.vertex());
  EXPECT_EQ(g.causes().size(), 1u);
}

TEST(Graph, BuilderRejectsKindClash) {
  FmeaGraph g("g");
  g.mode("slip");
  const std::string msg = graph_error([&] { g.cause("slip"); });
  EXPECT_THAT(msg, HasSubstr("'slip'"));
  EXPECT_THAT(msg, HasSubstr("already a mode"));
  EXPECT_THAT(msg, HasSubstr("cause"));
  EXPECT_THAT(graph_error([&] { g.effect("slip", 1.0); }), HasSubstr("already a mode"));
  g.cause("wet");
  EXPECT_THAT(graph_error([&] { g.mode("wet"); }), HasSubstr("already a cause"));
  EXPECT_EQ(g.causes().size(), 1u);
  EXPECT_EQ(g.modes().size(), 1u);
  EXPECT_TRUE(g.effects().empty());
  // effect(id) without severity only finds effects.
  EXPECT_THAT(graph_error([&] { g.effect("slip"); }), HasSubstr("no effect 'slip'"));
  EXPECT_THAT(graph_error([&] { g.effect("ghost"); }), HasSubstr("no effect 'ghost'"));
}

TEST(Graph, BuilderRejectsBadIds) {
  FmeaGraph g("rover");
  for (const char* bad : {"", "Slip", "9lives", "a-b", "a b", "_x"}) {
    const std::string msg = graph_error([&] { g.mode(bad); });
    std::string quoted = "'";
    quoted.append(bad).append("'");
    EXPECT_THAT(msg, HasSubstr(quoted));
    EXPECT_THAT(msg, HasSubstr("[a-z][a-z0-9_]*"));
    EXPECT_THAT(msg, HasSubstr("rover"));
  }
  EXPECT_THAT(graph_error([&] { g.cause("Bad"); }), HasSubstr("cause id 'Bad'"));
  EXPECT_THAT(graph_error([&] { g.effect("Bad", 1.0); }), HasSubstr("effect id 'Bad'"));
  EXPECT_TRUE(g.modes().empty());
  EXPECT_TRUE(g.causes().empty());
  EXPECT_TRUE(g.effects().empty());
}

TEST(Graph, LinkByIdRejectsUnknownIdsAndDuplicates) {
  FmeaGraph g("g");
  g.cause("a");
  g.mode("m");
  const std::string msg = graph_error([&] { g.link("a", "ghost", 0.5); });
  EXPECT_THAT(msg, HasSubstr("unknown id 'ghost'"));
  EXPECT_THAT(graph_error([&] { g.link("phantom", "m", 0.5); }), HasSubstr("unknown id 'phantom'"));
  EXPECT_EQ(g.num_links(), 0u);
  g.link("a", "m", 1.0);
  EXPECT_EQ(g.num_links(), 1u);
  EXPECT_THAT(graph_error([&] { g.link("a", "m", 1.0); }), HasSubstr("a -> m is declared twice"));
  EXPECT_EQ(g.num_links(), 1u);
}

TEST(Graph, ValidateRejectsEmptyGraph) {
  FmeaGraph empty("nothing");
  std::string msg = graph_error([&] { empty.validate(); });
  EXPECT_THAT(msg, HasSubstr("graph 'nothing'"));
  EXPECT_THAT(msg, HasSubstr("empty graph"));

  // Causes and modes but no effect is still empty for our purpose.
  FmeaGraph no_effects("half");
  no_effects.cause("a").leads_to(no_effects.mode("m"), 1.0);
  msg = graph_error([&] { no_effects.validate(); });
  EXPECT_THAT(msg, HasSubstr("empty graph"));
  EXPECT_THAT(msg, HasSubstr("0 effects"));
}

TEST(Graph, ValidateUsesSourceAsPrefix) {
  FmeaGraph g = small_graph();
  g.set_source("rover.json");
  g.cause("orphan");
  const std::string msg = graph_error([&] { g.validate(); });
  EXPECT_EQ(msg.rfind("rover.json: ", 0), 0u) << msg;
  EXPECT_THAT(msg, HasSubstr("cause 'orphan' has no outgoing link"));
}

TEST(Graph, ValidateRejectsWrongLinkKinds) {
  struct Case {
    const char* from;
    const char* to;
    const char* expected;
  };
  for (const Case& c : {Case{"a", "e1", "a cause cannot lead to a effect"},
                        Case{"m1", "m2", "a mode cannot lead to a mode"},
                        Case{"a", "b", "a cause cannot lead to a cause"},
                        Case{"e1", "e2", "a effect cannot lead to a effect"},
                        Case{"e2", "m1", "a effect cannot lead to a mode"},
                        Case{"m1", "a", "a mode cannot lead to a cause"}}) {
    FmeaGraph g = small_graph();
    g.cause("b").leads_to(g.mode("m1"), 1.0);
    EXPECT_NO_THROW(g.validate());
    // A p that keeps the row sums at 1 would be impossible here, so look only for the kind line.
    g.link(c.from, c.to, 0.0);
    const std::string msg = graph_error([&] { g.validate(); });
    EXPECT_THAT(msg, HasSubstr(std::string("link ") + c.from + " -> " + c.to + ": " + c.expected))
        << msg;
  }
}

TEST(Graph, ValidateNamesTheCycle) {
  FmeaGraph g = small_graph();
  // a -> m2 -> e2 -> a, named from any of its nodes.
  g.link("e2", "a", 0.0);
  const std::string msg = graph_error([&] { g.validate(); });
  EXPECT_TRUE(names_cycle(msg, {"a", "m2", "e2"})) << msg;
  EXPECT_THAT(msg, HasSubstr("DAG"));

  FmeaGraph h = small_graph();
  h.link("m1", "m2", 0.0);
  h.link("m2", "m1", 0.0);
  const std::string msg2 = graph_error([&] { h.validate(); });
  EXPECT_TRUE(names_cycle(msg2, {"m1", "m2"})) << msg2;
  EXPECT_FALSE(names_cycle(msg2, {"a", "m1"})) << msg2;

  // A self-loop is the shortest cycle.
  FmeaGraph loop = small_graph();
  loop.link("m1", "m1", 0.0);
  const std::string msg3 = graph_error([&] { loop.validate(); });
  EXPECT_TRUE(names_cycle(msg3, {"m1"})) << msg3;
}

TEST(Graph, ValidateRejectsBadProbabilities) {
  struct Case {
    double p;
    const char* printed;
  };
  for (const Case& c : {Case{-0.25, "-0.25"}, Case{1.5, "1.5"},
                        Case{std::numeric_limits<double>::quiet_NaN(), "nan"},
                        Case{std::numeric_limits<double>::infinity(), "inf"}}) {
    FmeaGraph g("probs");
    auto m = g.mode("m");
    g.cause("a").leads_to(m, c.p);
    m.leads_to(g.effect("e", 1.0), 1.0);
    const std::string msg = graph_error([&] { g.validate(); });
    EXPECT_THAT(msg, HasSubstr(std::string("link a -> m: p = ") + c.printed +
                               " is not a probability in [0, 1]"))
        << msg;
  }
}

TEST(Graph, ValidateBoundaryProbabilitiesAreFine) {
  FmeaGraph g("edges");
  auto m1 = g.mode("m1");
  auto m2 = g.mode("m2");
  g.cause("a").leads_to(m1, 1.0).leads_to(m2, 0.0);
  m1.leads_to(g.effect("e", 0.0), 1.0);
  m2.leads_to(g.effect("e"), 1.0);
  EXPECT_NO_THROW(g.validate());
}

TEST(Graph, ValidateRejectsRowSumWithTheSum) {
  FmeaGraph g("rows");
  auto m1 = g.mode("m1");
  auto m2 = g.mode("m2");
  g.cause("a").leads_to(m1, 0.5).leads_to(m2, 0.4);
  auto e = g.effect("e", 1.0);
  m1.leads_to(e, 1.0);
  m2.leads_to(e, 0.75);
  std::string msg = graph_error([&] { g.validate(); });
  EXPECT_THAT(msg, HasSubstr("cause 'a': outgoing p sum to 0.9, expected 1"));
  EXPECT_THAT(msg, HasSubstr("mode 'm2': outgoing p sum to 0.75, expected 1"));
  EXPECT_THAT(msg, Not(HasSubstr("'m1'")));

  // Within the tolerance is fine; a looser tolerance accepts more.
  FmeaGraph near("near");
  auto n1 = near.mode("m1");
  auto n2 = near.mode("m2");
  near.cause("a").leads_to(n1, 0.5 - 5e-7).leads_to(n2, 0.5);
  n1.leads_to(near.effect("e", 1.0), 0.5 + 4e-7).leads_to(near.effect("f", 1.0), 0.5 + 4e-7);
  n2.leads_to(near.effect("e"), 1.0);
  EXPECT_NO_THROW(near.validate());
  FmeaGraph far("far");
  auto f = far.mode("m");
  far.cause("a").leads_to(f, 0.99);
  f.leads_to(far.effect("e", 1.0), 1.0);
  EXPECT_THAT(graph_error([&] { far.validate(); }), HasSubstr("sum to 0.99"));
  ValidateOptions loose;
  loose.row_sum_tolerance = 0.02;
  EXPECT_NO_THROW(far.validate(loose));
}

TEST(Graph, ValidateRefusesToleranceThatIsNone) {
  // NaN made every row "off"; a negative one refused every graph; 1 accepted rows of zeros.
  const FmeaGraph g = small_graph();
  for (double bad : {std::nan(""), -1e-6, 1.0, HUGE_VAL}) {
    ValidateOptions options;
    options.row_sum_tolerance = bad;
    std::string error;
    EXPECT_FALSE(options.is_valid(&error)) << bad;
    EXPECT_THAT(error, HasSubstr("row_sum_tolerance = "));
    EXPECT_THAT(error, HasSubstr("expected a finite number in [0, 1)"));
    try {
      g.validate(options);
      ADD_FAILURE() << "validate accepted row_sum_tolerance " << bad;
    } catch (const std::invalid_argument& e) {
      EXPECT_EQ(std::string(e.what()), "invalid ValidateOptions: " + error);
    }
  }
  ValidateOptions exact;
  exact.row_sum_tolerance = 0.0;
  std::string error;
  EXPECT_TRUE(exact.is_valid(&error)) << error;
  EXPECT_NO_THROW(g.validate(exact));  // 0.6 + 0.4 and 0.5 + 0.5 are exactly 1 in binary
}

TEST(Graph, ValidateRejectsNodesWithoutOutgoingLinks) {
  FmeaGraph g = small_graph();
  g.cause("idle_cause");
  g.mode("dead_end");
  const std::string msg = graph_error([&] { g.validate(); });
  EXPECT_THAT(msg, HasSubstr("cause 'idle_cause' has no outgoing link"));
  EXPECT_THAT(msg, HasSubstr("mode 'dead_end' has no outgoing link"));
  // An effect with no incoming link is allowed.
  FmeaGraph h = small_graph();
  h.effect("unused", 0.3);
  EXPECT_NO_THROW(h.validate());
}

TEST(Graph, ValidateRejectsBadSeverities) {
  struct Case {
    double s;
    const char* printed;
  };
  for (const Case& c : {Case{-0.5, "-0.5"}, Case{std::numeric_limits<double>::infinity(), "inf"},
                        Case{std::numeric_limits<double>::quiet_NaN(), "nan"}}) {
    FmeaGraph g = small_graph();
    g.effect("e2", c.s);
    const std::string msg = graph_error([&] { g.validate(); });
    EXPECT_THAT(msg, HasSubstr(std::string("effect 'e2': severity ") + c.printed +
                               " must be finite and >= 0"))
        << msg;
    EXPECT_THAT(msg, Not(HasSubstr("'e1'")));
  }
}

TEST(Graph, ValidateListsEveryProblem) {
  FmeaGraph g = small_graph();
  g.cause("idle");
  g.effect("e1", -1.0);
  g.link("a", "e2", 0.0);
  try {
    g.validate();
    FAIL() << "expected GraphError";
  } catch (const GraphError& e) {
    EXPECT_EQ(e.problems().size(), 3u) << e.what();
    for (const auto& p : e.problems()) EXPECT_EQ(p.rfind("graph 'small': ", 0), 0u) << p;
  }
}

TEST(Graph, NormalizeRowsRescales) {
  FmeaGraph g("norm");
  auto m1 = g.mode("m1");
  auto m2 = g.mode("m2");
  g.cause("a").leads_to(m1, 3.0).leads_to(m2, 1.0);
  g.cause("b").leads_to(m2, 0.0);
  auto e = g.effect("e", 1.0);
  m1.leads_to(e, 0.5);
  m2.leads_to(e, 2.0);
  g.normalize_rows();
  EXPECT_DOUBLE_EQ(*g.link_p(*g.find("a"), m1.vertex()), 0.75);
  EXPECT_DOUBLE_EQ(*g.link_p(*g.find("a"), m2.vertex()), 0.25);
  EXPECT_DOUBLE_EQ(*g.link_p(m1.vertex(), e.vertex()), 1.0);
  EXPECT_DOUBLE_EQ(*g.link_p(m2.vertex(), e.vertex()), 1.0);
  // A row summing to 0 stays for validate() to report.
  EXPECT_EQ(*g.link_p(*g.find("b"), m2.vertex()), 0.0);
  EXPECT_THAT(graph_error([&] { g.validate(); }), HasSubstr("cause 'b': outgoing p sum to 0"));
}

TEST(Graph, EqualityComparesEverything) {
  const FmeaGraph g = small_graph();
  EXPECT_TRUE(g == small_graph());

  FmeaGraph renamed = small_graph();
  renamed.set_name("other");
  EXPECT_FALSE(g == renamed);

  FmeaGraph relabelled = small_graph();
  relabelled.mode("m1", "New label");
  EXPECT_FALSE(g == relabelled);

  FmeaGraph resevered = small_graph();
  resevered.effect("e1", 0.25);
  EXPECT_FALSE(g == resevered);

  FmeaGraph extra_node = small_graph();
  extra_node.effect("e3", 0.0);
  EXPECT_FALSE(g == extra_node);

  // Same links and ps but the links of a row differ in p.
  FmeaGraph other_p("small");
  {
    auto m1 = other_p.mode("m1");
    auto m2 = other_p.mode("m2");
    auto e1 = other_p.effect("e1", 0.2);
    auto e2 = other_p.effect("e2", 1.0, "Damage");
    other_p.cause("a", "Cause A").leads_to(m1, 0.4).leads_to(m2, 0.6);
    m1.leads_to(e1, 1.0);
    m2.leads_to(e1, 0.5).leads_to(e2, 0.5);
  }
  EXPECT_FALSE(g == other_p);

  // Same number of links but a different target.
  FmeaGraph other_link("small");
  {
    auto m1 = other_link.mode("m1");
    auto m2 = other_link.mode("m2");
    auto e1 = other_link.effect("e1", 0.2);
    auto e2 = other_link.effect("e2", 1.0, "Damage");
    other_link.cause("a", "Cause A").leads_to(m1, 0.6).leads_to(m2, 0.4);
    m1.leads_to(e2, 1.0);
    m2.leads_to(e1, 0.5).leads_to(e2, 0.5);
  }
  EXPECT_FALSE(g == other_link);

  // Declaration order is part of the graph (it is the table order).
  FmeaGraph reordered("small");
  {
    auto m2 = reordered.mode("m2");
    auto m1 = reordered.mode("m1");
    auto e1 = reordered.effect("e1", 0.2);
    auto e2 = reordered.effect("e2", 1.0, "Damage");
    reordered.cause("a", "Cause A").leads_to(m1, 0.6).leads_to(m2, 0.4);
    m1.leads_to(e1, 1.0);
    m2.leads_to(e1, 0.5).leads_to(e2, 0.5);
  }
  EXPECT_FALSE(g == reordered);
}

TEST(Graph, DotHasEveryNodeAndLink) {
  const std::string dot = small_graph().to_dot();
  EXPECT_THAT(dot, HasSubstr("digraph"));
  EXPECT_THAT(dot, HasSubstr("rankdir=LR"));
  EXPECT_THAT(dot, HasSubstr("label=\"small\""));
  EXPECT_THAT(dot, HasSubstr("label=\"Cause A\", shape=box"));
  EXPECT_THAT(dot, HasSubstr("label=\"m1\", shape=ellipse"));
  EXPECT_THAT(dot, HasSubstr("label=\"Damage\\nseverity 1\", shape=octagon"));
  EXPECT_THAT(dot, HasSubstr("label=\"e1\\nseverity 0.2\""));
  EXPECT_THAT(dot, HasSubstr("[label=\"0.6\"]"));
  EXPECT_THAT(dot, HasSubstr("[label=\"0.4\"]"));
  std::size_t arrows = 0;
  for (std::size_t at = dot.find("->"); at != std::string::npos; at = dot.find("->", at + 2)) {
    ++arrows;
  }
  EXPECT_EQ(arrows, 5u);
}

}  // namespace
}  // namespace fmea::semantics
