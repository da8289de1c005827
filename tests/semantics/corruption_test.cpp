#include "fmea/semantics/corruption.hpp"

#include "test_graphs.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <set>
#include <stdexcept>
#include <string>
#include <tuple>
#include <vector>

namespace fmea::semantics {
namespace {

using ::testing::HasSubstr;

using Entry = std::tuple<std::string, int, int, double, double>;

// Every entry that differs between two table sets, computed here, in a canonical order.
std::vector<Entry> differences(const Tables& a, const Tables& b) {
  std::vector<Entry> out;
  auto matrix = [&](const Matrix& x, const Matrix& y, const char* name) {
    for (int r = 0; r < x.rows(); ++r) {
      for (int c = 0; c < x.cols(); ++c) {
        if (x(r, c) != y(r, c)) out.emplace_back(name, r, c, x(r, c), y(r, c));
      }
    }
  };
  matrix(a.w_cm, b.w_cm, "w_cm");
  matrix(a.w_me, b.w_me, "w_me");
  for (int e = 0; e < a.severity.size(); ++e) {
    if (a.severity[e] != b.severity[e])
      out.emplace_back("severity", e, 0, a.severity[e], b.severity[e]);
  }
  std::sort(out.begin(), out.end());
  return out;
}

std::vector<Entry> reported(const CorruptionResult& r) {
  std::vector<Entry> out;
  for (const auto& c : r.changed) out.emplace_back(c.table, c.row, c.col, c.before, c.after);
  std::sort(out.begin(), out.end());
  return out;
}

bool same_tables(const Tables& a, const Tables& b) {
  return a.schema == b.schema && a.w_cm == b.w_cm && a.w_me == b.w_me && a.severity == b.severity &&
         a.cm_support == b.cm_support && a.me_support == b.me_support;
}

constexpr CorruptionKind kAllKinds[] = {CorruptionKind::kLinkFlip, CorruptionKind::kSeverity,
                                        CorruptionKind::kRowPerm, CorruptionKind::kColumnPerm,
                                        CorruptionKind::kJoint};

struct KindAndShape {
  CorruptionKind kind;
  testing::Shape shape;
};
void PrintTo(const KindAndShape& p, std::ostream* os) {
  *os << to_string(p.kind) << " on " << p.shape.name;
}

std::vector<KindAndShape> kinds_and_shapes() {
  std::vector<KindAndShape> out;
  for (auto kind : kAllKinds) {
    for (const auto& shape : testing::test_shapes()) out.push_back({kind, shape});
  }
  return out;
}

class CorruptionOverShapes : public ::testing::TestWithParam<KindAndShape> {
 protected:
  void SetUp() override { tables_ = testing::shape_tables(GetParam().shape); }
  CorruptionOptions options(std::uint64_t seed) const {
    CorruptionOptions o;
    o.seed = seed;
    o.flip_rows = GetParam().shape.causes == 2 ? 2 : 3;
    return o;
  }
  Tables tables_;
};

TEST_P(CorruptionOverShapes, SameSeedSameResult) {
  const auto a = corrupt(tables_, GetParam().kind, options(5));
  const auto b = corrupt(tables_, GetParam().kind, options(5));
  EXPECT_TRUE(same_tables(a.tables, b.tables));
  EXPECT_EQ(reported(a), reported(b));
  EXPECT_EQ(a.description, b.description);
  EXPECT_FALSE(a.changed.empty());
}

TEST_P(CorruptionOverShapes, DifferentSeedsDiffer) {
  std::set<std::vector<Entry>> outcomes;
  for (std::uint64_t seed = 0; seed < 8; ++seed) {
    outcomes.insert(reported(corrupt(tables_, GetParam().kind, options(seed))));
  }
  // Two rows (columns) admit a single derangement, the swap, whatever the seed.
  const bool single =
      (GetParam().shape.causes == 2 && GetParam().kind == CorruptionKind::kRowPerm) ||
      (GetParam().shape.effects == 2 && GetParam().kind == CorruptionKind::kColumnPerm);
  if (single) {
    EXPECT_EQ(outcomes.size(), 1u);
    return;
  }
  EXPECT_GE(outcomes.size(), 4u);
  EXPECT_FALSE(same_tables(corrupt(tables_, GetParam().kind, options(1)).tables,
                           corrupt(tables_, GetParam().kind, options(2)).tables));
}

TEST_P(CorruptionOverShapes, RowsStayStochasticAndChangedListsExactlyTheDifferences) {
  for (std::uint64_t seed = 0; seed < 5; ++seed) {
    const auto r = corrupt(tables_, GetParam().kind, options(seed));
    EXPECT_EQ(r.tables.check(), "") << r.description;
    EXPECT_EQ(r.tables.schema, tables_.schema);
    EXPECT_EQ(reported(r), differences(tables_, r.tables)) << r.description;
    EXPECT_EQ(r.changed.size(), reported(r).size());
    EXPECT_THAT(r.description,
                HasSubstr(std::string(to_string(GetParam().kind == CorruptionKind::kJoint
                                                    ? CorruptionKind::kLinkFlip
                                                    : GetParam().kind))));
    for (const auto& c : r.changed) {
      if (c.table == "severity") {
        EXPECT_EQ(c.col, 0);
      }
    }
  }
}

INSTANTIATE_TEST_SUITE_P(KindsAndShapes, CorruptionOverShapes,
                         ::testing::ValuesIn(kinds_and_shapes()), [](const auto& info) {
                           std::string kind(to_string(info.param.kind));
                           std::replace(kind.begin(), kind.end(), '-', '_');
                           return kind + "_" + info.param.shape.name;
                         });

class CorruptionShapes : public ::testing::TestWithParam<testing::Shape> {
 protected:
  void SetUp() override { tables_ = testing::shape_tables(GetParam()); }
  Tables tables_;
};

TEST_P(CorruptionShapes, LinkFlipSwapsTwoSupportedEntriesInKRows) {
  const int k = GetParam().causes == 2 ? 2 : 3;
  for (std::uint64_t seed = 0; seed < 10; ++seed) {
    CorruptionOptions o;
    o.seed = seed;
    o.flip_rows = k;
    const auto r = corrupt(tables_, CorruptionKind::kLinkFlip, o);
    EXPECT_EQ(r.tables.cm_support, tables_.cm_support);
    EXPECT_EQ(r.tables.me_support, tables_.me_support);
    EXPECT_EQ(r.tables.severity, tables_.severity);
    std::map<std::pair<std::string, int>, std::vector<ChangedEntry>> by_row;
    for (const auto& c : r.changed) by_row[{c.table, c.row}].push_back(c);
    // No row of these tables is constant, so every chosen row changes.
    EXPECT_EQ(static_cast<int>(by_row.size()), k) << r.description;
    for (const auto& [row, entries] : by_row) {
      ASSERT_EQ(entries.size(), 2u) << row.first << " row " << row.second;
      EXPECT_EQ(entries[0].before, entries[1].after);
      EXPECT_EQ(entries[1].before, entries[0].after);
      const Support& s = row.first == "w_cm" ? tables_.cm_support : tables_.me_support;
      EXPECT_TRUE(s(row.second, entries[0].col));
      EXPECT_TRUE(s(row.second, entries[1].col));
    }
  }
}

// The old row (or column) index each new one came from; -1 if it matches none.
std::vector<int> sources(const Matrix& before, const Matrix& after, bool columns) {
  const int n = static_cast<int>(columns ? after.cols() : after.rows());
  std::vector<int> from(n, -1);
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) {
      const bool same = columns ? after.col(i) == before.col(j) : after.row(i) == before.row(j);
      if (same) {
        from[i] = j;
        break;
      }
    }
  }
  return from;
}

void expect_derangement_of(const std::vector<int>& from, int moved) {
  std::vector<int> sorted = from;
  std::sort(sorted.begin(), sorted.end());
  for (int i = 0; i < static_cast<int>(sorted.size()); ++i)
    ASSERT_EQ(sorted[i], i) << "not a permutation";
  int moved_count = 0;
  for (int i = 0; i < static_cast<int>(from.size()); ++i) moved_count += from[i] != i;
  EXPECT_EQ(moved_count, moved);
}

TEST_P(CorruptionShapes, RowPermIsADerangementOfRows) {
  const int n = tables_.num_causes();
  for (int count : {0, 2, n}) {
    for (std::uint64_t seed = 0; seed < 6; ++seed) {
      CorruptionOptions o;
      o.seed = seed;
      o.permute_count = count;
      const auto r = corrupt(tables_, CorruptionKind::kRowPerm, o);
      EXPECT_EQ(r.tables.w_me, tables_.w_me);
      EXPECT_EQ(r.tables.me_support, tables_.me_support);
      EXPECT_EQ(r.tables.severity, tables_.severity);
      const auto from = sources(tables_.w_cm, r.tables.w_cm, false);
      expect_derangement_of(from, count == 0 ? n : count);
      // The support moves with its row.
      for (int i = 0; i < n; ++i) {
        EXPECT_EQ(r.tables.cm_support.row(i), tables_.cm_support.row(from[i]));
      }
    }
  }
}

TEST_P(CorruptionShapes, ColumnPermIsADerangementOfColumns) {
  const int n = tables_.num_effects();
  for (int count : {0, 2, n}) {
    for (std::uint64_t seed = 0; seed < 6; ++seed) {
      CorruptionOptions o;
      o.seed = seed;
      o.permute_count = count;
      const auto r = corrupt(tables_, CorruptionKind::kColumnPerm, o);
      EXPECT_EQ(r.tables.w_cm, tables_.w_cm);
      EXPECT_EQ(r.tables.cm_support, tables_.cm_support);
      // Effects keep their severities: the probabilities are what moves.
      EXPECT_EQ(r.tables.severity, tables_.severity);
      const auto from = sources(tables_.w_me, r.tables.w_me, true);
      expect_derangement_of(from, count == 0 ? n : count);
      for (int i = 0; i < n; ++i) {
        EXPECT_EQ(r.tables.me_support.col(i), tables_.me_support.col(from[i]));
      }
    }
  }
}

TEST_P(CorruptionShapes, SeverityFactorsAreWithinBounds) {
  for (double f : {1.5, 4.0}) {
    std::vector<double> log_factors;
    for (std::uint64_t seed = 0; seed < 200; ++seed) {
      CorruptionOptions o;
      o.seed = seed;
      o.severity_factor = f;
      const auto r = corrupt(tables_, CorruptionKind::kSeverity, o);
      EXPECT_EQ(r.tables.w_cm, tables_.w_cm);
      EXPECT_EQ(r.tables.w_me, tables_.w_me);
      for (int e = 0; e < tables_.num_effects(); ++e) {
        const double ratio = r.tables.severity[e] / tables_.severity[e];
        EXPECT_GE(ratio, 1.0 / f * (1 - 1e-12));
        EXPECT_LE(ratio, f * (1 + 1e-12));
        log_factors.push_back(std::log(ratio));
      }
    }
    // Log-uniform on [-log f, log f]: mean 0, standard deviation log f / sqrt 3; within 5 sigma.
    double mean = 0.0;
    for (double x : log_factors) mean += x;
    mean /= static_cast<double>(log_factors.size());
    const double sigma = std::log(f) / std::sqrt(3.0) / std::sqrt(double(log_factors.size()));
    EXPECT_NEAR(mean, 0.0, 5 * sigma);
    // Both ends of the range are reached (within 10%).
    EXPECT_LT(*std::min_element(log_factors.begin(), log_factors.end()), -0.9 * std::log(f));
    EXPECT_GT(*std::max_element(log_factors.begin(), log_factors.end()), 0.9 * std::log(f));
  }
}

TEST_P(CorruptionShapes, JointAppliesEveryOperator) {
  CorruptionOptions o;
  o.seed = 3;
  o.flip_rows = GetParam().causes == 2 ? 2 : 3;
  const auto r = corrupt(tables_, CorruptionKind::kJoint, o);
  EXPECT_EQ(r.tables.check(), "");
  for (const char* part : {"link-flip:", "severity:", "row-perm:", "col-perm:"}) {
    EXPECT_THAT(r.description, HasSubstr(part));
  }
  std::set<std::string> touched;
  for (const auto& c : r.changed) touched.insert(c.table);
  EXPECT_EQ(touched, (std::set<std::string>{"severity", "w_cm", "w_me"}));
  EXPECT_EQ(reported(r), differences(tables_, r.tables));
}

INSTANTIATE_TEST_SUITE_P(Shapes, CorruptionShapes, ::testing::ValuesIn(testing::test_shapes()),
                         [](const auto& info) { return info.param.name; });

TEST(Corruption, RowPermDescriptionNamesTheMoves) {
  const Tables t = testing::shape_tables(testing::test_shapes()[0]);
  CorruptionOptions o;
  const auto r = corrupt(t, CorruptionKind::kRowPerm, o);
  EXPECT_EQ(r.description, "row-perm: c0<-c1; c1<-c0;");
}

TEST(Corruption, KindNamesRoundTrip) {
  for (auto kind : kAllKinds) EXPECT_EQ(parse_corruption_kind(to_string(kind)), kind);
  EXPECT_EQ(to_string(CorruptionKind::kLinkFlip), "link-flip");
  EXPECT_EQ(to_string(CorruptionKind::kSeverity), "severity");
  EXPECT_EQ(to_string(CorruptionKind::kRowPerm), "row-perm");
  EXPECT_EQ(to_string(CorruptionKind::kColumnPerm), "col-perm");
  EXPECT_EQ(to_string(CorruptionKind::kJoint), "joint");
  try {
    parse_corruption_kind("row_perm");
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), HasSubstr("'row_perm'"));
    EXPECT_THAT(e.what(), HasSubstr("row-perm"));
    EXPECT_THAT(e.what(), HasSubstr("col-perm"));
  }
}

TEST(Corruption, BadOptionsAreRejected) {
  const Tables t = testing::shape_tables(testing::test_shapes()[1]);
  struct Case {
    CorruptionOptions options;
    std::string expected;
  };
  auto with = [](auto set) {
    CorruptionOptions o;
    set(o);
    return o;
  };
  const std::vector<Case> cases = {
      {with([](CorruptionOptions& o) { o.flip_rows = 0; }), "flip_rows must be >= 1, got 0"},
      {with([](CorruptionOptions& o) { o.flip_rows = -2; }), "flip_rows must be >= 1, got -2"},
      {with([](CorruptionOptions& o) { o.severity_factor = 1.0; }), "severity_factor must be"},
      {with([](CorruptionOptions& o) { o.severity_factor = 0.5; }), "severity_factor must be"},
      {with([](CorruptionOptions& o) { o.severity_factor = std::nan(""); }),
       "severity_factor must be"},
      {with([](CorruptionOptions& o) {
         o.severity_factor = std::numeric_limits<double>::infinity();
       }),
       "severity_factor must be"},
      {with([](CorruptionOptions& o) { o.permute_count = 1; }), "permute_count must be 0 (all)"},
      {with([](CorruptionOptions& o) { o.permute_count = -1; }), "permute_count must be 0 (all)"},
  };
  for (const Case& c : cases) {
    std::string error;
    EXPECT_FALSE(c.options.is_valid(&error));
    EXPECT_THAT(error, HasSubstr(c.expected));
    for (auto kind : kAllKinds) {
      try {
        corrupt(t, kind, c.options);
        ADD_FAILURE() << "accepted options: " << c.expected;
      } catch (const std::invalid_argument& e) {
        EXPECT_THAT(e.what(), HasSubstr(c.expected));
      }
    }
  }
  std::string error;
  EXPECT_TRUE(CorruptionOptions().is_valid(&error));
}

TEST(Corruption, TablesTooSmallAreRejected) {
  const Tables paper = testing::shape_tables(testing::test_shapes()[1]);
  CorruptionOptions too_many;
  too_many.permute_count = 7;  // 6 causes, 4 effects
  EXPECT_THROW(corrupt(paper, CorruptionKind::kRowPerm, too_many), std::invalid_argument);
  too_many.permute_count = 5;
  EXPECT_NO_THROW(corrupt(paper, CorruptionKind::kRowPerm, too_many));
  EXPECT_THROW(corrupt(paper, CorruptionKind::kColumnPerm, too_many), std::invalid_argument);
  CorruptionOptions flips;
  flips.flip_rows = 12;  // 6 + 5 rows
  EXPECT_THROW(corrupt(paper, CorruptionKind::kLinkFlip, flips), std::invalid_argument);
  flips.flip_rows = 11;
  EXPECT_NO_THROW(corrupt(paper, CorruptionKind::kLinkFlip, flips));

  // One cause, one mode, one effect: nothing to permute or flip.
  FmeaGraph g("tiny");
  auto m = g.mode("m");
  g.cause("c").leads_to(m, 1.0);
  m.leads_to(g.effect("e", 1.0), 1.0);
  const Tables tiny = tables_from_graph(g);
  for (auto kind : {CorruptionKind::kLinkFlip, CorruptionKind::kRowPerm,
                    CorruptionKind::kColumnPerm, CorruptionKind::kJoint}) {
    EXPECT_THROW(corrupt(tiny, kind, CorruptionOptions()), std::invalid_argument)
        << to_string(kind);
  }
  EXPECT_NO_THROW(corrupt(tiny, CorruptionKind::kSeverity, CorruptionOptions()));
}

// What `fmeanet graph corrupt` and `fmeanet reproduce` name a corrupted copy (corrupt() keeps
// the source's schema, so the name must come from here).
TEST(CorruptedName, SourceKindAndSeed) {
  EXPECT_EQ(corrupted_name("paper-true", CorruptionKind::kLinkFlip, 7),
            "paper-true-link-flip-seed7");
  EXPECT_EQ(corrupted_name("plant", CorruptionKind::kColumnPerm, 0), "plant-col-perm-seed0");
}

}  // namespace
}  // namespace fmea::semantics
