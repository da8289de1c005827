#include "fmea/semantics/presets.hpp"

#include "fmea/semantics/json_io.hpp"
#include "fmea/semantics/tables.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

namespace fmea::semantics {
namespace {

using ::testing::HasSubstr;
using ::testing::UnorderedElementsAre;

// The paper's tables, typed from its text (Tables VII and VIII).
// Rows: slippery_terrain, loose_gravel, obstacle_dense_corridor, low_visibility,
// comm_interference, low_battery. Columns: slip, collision, stall, loc_drift, comm_drop.
constexpr double kTable7a[6][5] = {{0.20, 0.65, 0.05, 0.07, 0.03}, {0.20, 0.10, 0.55, 0.10, 0.05},
                                   {0.50, 0.35, 0.05, 0.08, 0.02}, {0.05, 0.10, 0.05, 0.70, 0.10},
                                   {0.05, 0.05, 0.05, 0.55, 0.30}, {0.05, 0.05, 0.75, 0.10, 0.05}};
constexpr double kTable7b[6][5] = {{0.70, 0.15, 0.05, 0.07, 0.03}, {0.20, 0.10, 0.55, 0.10, 0.05},
                                   {0.15, 0.70, 0.05, 0.08, 0.02}, {0.05, 0.10, 0.05, 0.70, 0.10},
                                   {0.05, 0.05, 0.05, 0.15, 0.70}, {0.05, 0.05, 0.75, 0.10, 0.05}};
// Rows: slip, collision, stall, loc_drift, comm_drop. Columns: delay, coverage_loss, damage, abort.
constexpr double kTable8c[5][4] = {{0.25, 0.60, 0.10, 0.05},
                                   {0.45, 0.10, 0.25, 0.20},
                                   {0.15, 0.65, 0.10, 0.10},
                                   {0.10, 0.75, 0.10, 0.05},
                                   {0.15, 0.60, 0.05, 0.20}};
constexpr double kTable8d[5][4] = {{0.65, 0.20, 0.10, 0.05},
                                   {0.15, 0.10, 0.55, 0.20},
                                   {0.15, 0.65, 0.10, 0.10},
                                   {0.10, 0.75, 0.10, 0.05},
                                   {0.15, 0.25, 0.05, 0.55}};
constexpr double kSeverity[4] = {0.05, 0.15, 1.0, 0.9};

const std::vector<std::string> kCauses = {"slippery_terrain",        "loose_gravel",
                                          "obstacle_dense_corridor", "low_visibility",
                                          "comm_interference",       "low_battery"};
const std::vector<std::string> kModes = {"slip", "collision", "stall", "loc_drift", "comm_drop"};
const std::vector<std::string> kEffects = {"delay", "coverage_loss", "damage", "abort"};

// Expected severity of each cause from the typed tables.
std::vector<double> expected_severity(const double (&w_cm)[6][5], const double (&w_me)[5][4]) {
  std::vector<double> out(6, 0.0);
  for (int c = 0; c < 6; ++c) {
    for (int m = 0; m < 5; ++m) {
      for (int e = 0; e < 4; ++e) out[c] += w_cm[c][m] * w_me[m][e] * kSeverity[e];
    }
  }
  return out;
}

void expect_paper_tables(const Tables& t, const double (&w_cm)[6][5], const double (&w_me)[5][4]) {
  ASSERT_EQ(t.num_causes(), 6);
  ASSERT_EQ(t.num_modes(), 5);
  ASSERT_EQ(t.num_effects(), 4);
  EXPECT_EQ(t.schema.cause_ids, kCauses);
  EXPECT_EQ(t.schema.mode_ids, kModes);
  EXPECT_EQ(t.schema.effect_ids, kEffects);
  for (int c = 0; c < 6; ++c) {
    for (int m = 0; m < 5; ++m) {
      EXPECT_DOUBLE_EQ(t.w_cm(c, m), w_cm[c][m]) << kCauses[c] << " -> " << kModes[m];
    }
  }
  for (int m = 0; m < 5; ++m) {
    for (int e = 0; e < 4; ++e) {
      EXPECT_DOUBLE_EQ(t.w_me(m, e), w_me[m][e]) << kModes[m] << " -> " << kEffects[e];
    }
  }
  for (int e = 0; e < 4; ++e) EXPECT_EQ(t.severity[e], kSeverity[e]);
  // Every entry of the paper's tables is a link.
  EXPECT_TRUE(t.cm_support.all());
  EXPECT_TRUE(t.me_support.all());
}

TEST(Presets, NamesAndText) {
  EXPECT_THAT(preset_names(), UnorderedElementsAre("paper-true", "paper-misspecified"));
  for (const auto& name : preset_names()) {
    const auto text = preset_json(name);
    ASSERT_TRUE(text.has_value()) << name;
    EXPECT_THAT(*text, HasSubstr("\"" + name + "\""));
  }
  EXPECT_FALSE(preset_json("paper").has_value());
  EXPECT_FALSE(preset_json("").has_value());
}

TEST(Presets, UnknownNameListsTheKnownOnes) {
  try {
    load_preset("paper-false");
    FAIL() << "expected GraphError";
  } catch (const GraphError& e) {
    EXPECT_THAT(e.what(), HasSubstr("unknown preset 'paper-false'"));
    EXPECT_THAT(e.what(), HasSubstr("paper-true"));
    EXPECT_THAT(e.what(), HasSubstr("paper-misspecified"));
  }
}

TEST(Presets, PaperTrueIsTablesSevenBAndEightD) {
  const FmeaGraph g = load_preset("paper-true");
  EXPECT_EQ(g.name(), "paper-true");
  EXPECT_NO_THROW(g.validate());
  expect_paper_tables(tables_from_graph(g), kTable7b, kTable8d);
}

TEST(Presets, PaperMisspecifiedIsTablesSevenAAndEightC) {
  const FmeaGraph g = load_preset("paper-misspecified");
  EXPECT_EQ(g.name(), "paper-misspecified");
  EXPECT_NO_THROW(g.validate());
  expect_paper_tables(tables_from_graph(g), kTable7a, kTable8c);
}

TEST(Presets, OnlyTheBoldRowsDiffer) {
  const Tables truth = tables_from_graph(load_preset("paper-true"));
  const Tables prior = tables_from_graph(load_preset("paper-misspecified"));
  EXPECT_EQ(truth.schema.cause_ids, prior.schema.cause_ids);
  EXPECT_EQ(truth.severity, prior.severity);
  // Table VII: slippery_terrain, obstacle_dense_corridor and comm_interference are mis-specified.
  for (int c = 0; c < 6; ++c) {
    const bool bold = c == 0 || c == 2 || c == 4;
    EXPECT_EQ(truth.w_cm.row(c) != prior.w_cm.row(c), bold) << kCauses[c];
  }
  // Table VIII: slip, collision and comm_drop are.
  for (int m = 0; m < 5; ++m) {
    const bool bold = m == 0 || m == 1 || m == 4;
    EXPECT_EQ(truth.w_me.row(m) != prior.w_me.row(m), bold) << kModes[m];
  }
}

TEST(Presets, CausesDifferAboutTwofoldAndRankDifferently) {
  const Tables truth = tables_from_graph(load_preset("paper-true"));
  const Tables prior = tables_from_graph(load_preset("paper-misspecified"));
  const std::vector<double> true_s = expected_severity(kTable7b, kTable8d);
  const std::vector<double> prior_s = expected_severity(kTable7a, kTable8c);
  for (int c = 0; c < 6; ++c) {
    EXPECT_NEAR(truth.cause_severity()[c], true_s[c], 1e-12);
    EXPECT_NEAR(prior.cause_severity()[c], prior_s[c], 1e-12);
  }
  const double ratio = *std::max_element(true_s.begin(), true_s.end()) /
                       *std::min_element(true_s.begin(), true_s.end());
  EXPECT_GE(ratio, 1.7);
  EXPECT_LE(ratio, 2.3);
  const auto argmax = [](const std::vector<double>& v) {
    return std::max_element(v.begin(), v.end()) - v.begin();
  };
  EXPECT_NE(argmax(true_s), argmax(prior_s));
  Eigen::Index true_top = 0, prior_top = 0;
  truth.cause_severity().maxCoeff(&true_top);
  prior.cause_severity().maxCoeff(&prior_top);
  EXPECT_EQ(kCauses[true_top], "obstacle_dense_corridor");
  EXPECT_EQ(kCauses[prior_top], "slippery_terrain");
}

// The compiled-in text is the file shipped in semantics/presets/.
TEST(Presets, CompiledTextIsTheShippedFile) {
  // The source tree: $FMEA_SOURCE_DIR (set by ctest) or the one this file was compiled from.
  std::filesystem::path root =
      std::filesystem::path(__FILE__).parent_path().parent_path().parent_path();
  if (const char* env = std::getenv("FMEA_SOURCE_DIR");
      env && std::filesystem::exists(std::filesystem::path(env) / "semantics" / "presets")) {
    root = env;
  }
  for (const auto& name : preset_names()) {
    const auto path = root / "semantics" / "presets" / (name + ".json");
    ASSERT_TRUE(std::filesystem::exists(path)) << path;
    EXPECT_EQ(read_file(path.string()), *preset_json(name)) << path;
    EXPECT_TRUE(load_graph(path.string()) == load_preset(name));
  }
}

}  // namespace
}  // namespace fmea::semantics
