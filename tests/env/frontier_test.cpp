// The planners' frontier (frontier.hpp): its envelope, the coverage at a given risk, and the sweep
// in the rooms world, where declining crossings trades coverage for risk.
#include "fmea/env/frontier.hpp"

#include "env_test_util.hpp"
#include "fmea/env/map.hpp"
#include "fmea/semantics/presets.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>

namespace fmea::env {
namespace {

FrontierPoint at(double j_risk, double coverage) {
  FrontierPoint p;
  p.j_risk.mean = j_risk;
  p.safe_coverage.mean = coverage;
  return p;
}

// Points below the upper concave hull, and past the highest coverage, are not on the envelope;
// equal risks keep the best coverage.
TEST(FrontierEnvelope, IsTheNonDecreasingUpperConcaveHull) {
  const std::vector<FrontierPoint> points{at(1, 50), at(2, 60), at(1.5, 40), at(3, 90),
                                          at(4, 85), at(1, 45), at(0, 20)};
  const auto env = frontier_envelope(points, at(0, 26));
  ASSERT_EQ(env.size(), 3u);
  EXPECT_EQ(env[0].j_risk, 0.0);
  EXPECT_EQ(env[0].safe_coverage, 26.0);
  EXPECT_EQ(env[1].j_risk, 1.0);
  EXPECT_EQ(env[1].safe_coverage, 50.0);
  EXPECT_EQ(env[2].j_risk, 3.0);
  EXPECT_EQ(env[2].safe_coverage, 90.0);

  EXPECT_DOUBLE_EQ(coverage_at_risk(env, 0.5), 38.0);
  EXPECT_DOUBLE_EQ(coverage_at_risk(env, 2.0), 70.0);
  EXPECT_DOUBLE_EQ(coverage_at_risk(env, 7.0), 90.0);
  EXPECT_DOUBLE_EQ(coverage_at_risk(env, 0.0), 26.0);
  EXPECT_THROW(coverage_at_risk(env, -1.0), std::invalid_argument);
  EXPECT_THROW(coverage_at_risk(env, std::nan("")), std::invalid_argument);
  EXPECT_THROW(coverage_at_risk({}, 1.0), std::invalid_argument);

  // One point alone, and every point below the risk-free one.
  EXPECT_EQ(frontier_envelope({}, at(0, 30)).size(), 1u);
  const auto flat = frontier_envelope({at(2, 10), at(3, 20)}, at(0, 30));
  ASSERT_EQ(flat.size(), 1u);
  EXPECT_DOUBLE_EQ(coverage_at_risk(flat, 5.0), 30.0);
}

TEST(FrontierOptions, NamesTheBadField) {
  std::string error;
  FrontierOptions o;
  EXPECT_TRUE(o.is_valid(&error)) << error;
  o.cell_worths = {0.1, -1.0};
  EXPECT_FALSE(o.is_valid(&error));
  EXPECT_NE(error.find("cell_worth -1"), std::string::npos) << error;
  o.cell_worths = {};
  EXPECT_FALSE(o.is_valid(&error));
  o = {};
  o.episodes_per_map = 0;
  EXPECT_FALSE(o.is_valid(&error));
  EXPECT_NE(error.find("episodes_per_map"), std::string::npos) << error;
  o = {};
  o.lambda = INFINITY;
  EXPECT_FALSE(o.is_valid(&error));
}

// The quick rooms world with mismatch doorways (docs/RESULTS.md), its first 10 maps.
EnvConfig rooms_mismatch(const semantics::Tables& prior) {
  EnvConfig c = testing::quick_setting(MapLayout::kRooms);
  c.num_maps = 10;
  c.rooms.doorway_pairs =
      mismatched_cause_pairs(crossing_prices(c, c.truth, CrossingCost::kExpectedDwell),
                             crossing_prices(c, prior, CrossingCost::kExpectedDwell));
  return c;
}

// In rooms, where most safe cells lie behind a crossing, the sweep runs from a risk-free planner
// that covers the start rooms only to today's oracle-risk, through planners in between: the
// frontier has a point strictly inside, which a planner that cannot decline does not give.
TEST(MeasureFrontier, TracesCoverageAgainstRiskInRooms) {
  const auto prior = semantics::tables_from_graph(semantics::load_preset("paper-misspecified"));
  const EnvConfig c = rooms_mismatch(prior);
  FrontierOptions o;
  const FrontierReport r = measure_frontier(c, &prior, o);
  EXPECT_EQ(r.maps, 10);
  EXPECT_EQ(r.episodes, 10);
  ASSERT_EQ(r.with_truth.points.size(), o.cell_worths.size());
  ASSERT_TRUE(r.with_prior.has_value());

  const FrontierPoint& none = r.with_truth.points.front();  // cell_worth 0
  const FrontierPoint& all = r.with_truth.points.back();    // never declines
  EXPECT_EQ(none.cell_worth, 0.0);
  EXPECT_EQ(none.j_risk.mean, 0.0);
  EXPECT_EQ(none.violations.mean, 0.0);
  EXPECT_EQ(r.oracle_safe.j_risk.mean, 0.0);
  EXPECT_LT(none.safe_coverage.mean, 60.0);  // the start rooms
  EXPECT_GT(all.safe_coverage.mean, 80.0);
  EXPECT_GT(all.j_risk.mean, 1.0);

  // The never-declining end is oracle-risk as evaluations play it, episode for episode.
  OracleRisk plain(c, crossing_prices(c, c.truth, o.crossing_cost), o.lambda);
  const auto direct = run_reference_episodes(c, 1, o.seed, plain);
  double j = 0.0;
  for (const auto& e : direct) j += e.j_risk;
  EXPECT_DOUBLE_EQ(all.j_risk.mean, j / static_cast<double>(direct.size()));

  bool inside = false;
  for (const auto& p : r.with_truth.points) {
    inside |= p.safe_coverage.mean > none.safe_coverage.mean + 5.0 &&
              p.safe_coverage.mean < all.safe_coverage.mean - 5.0 &&
              p.j_risk.mean < all.j_risk.mean;
  }
  EXPECT_TRUE(inside) << format_frontier(r);

  const auto& env = r.with_truth.envelope;
  ASSERT_GE(env.size(), 3u) << format_frontier(r);
  for (std::size_t i = 1; i < env.size(); ++i) {
    EXPECT_GT(env[i].j_risk, env[i - 1].j_risk);
    EXPECT_GE(env[i].safe_coverage, env[i - 1].safe_coverage);
  }
  // A policy on the frontier has no gap; one below it has the distance as its gap.
  const CoverageGap on = coverage_gap(r, env[1].safe_coverage, env[1].j_risk);
  EXPECT_NEAR(on.gap, 0.0, 1e-9);
  EXPECT_FALSE(on.beyond_sweep);
  const CoverageGap below = coverage_gap(r, env[1].safe_coverage - 12.5, env[1].j_risk);
  EXPECT_NEAR(below.gap, 12.5, 1e-9);
  EXPECT_TRUE(coverage_gap(r, 50.0, env.back().j_risk + 1.0).beyond_sweep);

  const nlohmann::json json = frontier_to_json(r);
  EXPECT_TRUE(json["with_truth"]["points"].back()["cell_worth"].is_null());
  EXPECT_EQ(json["with_truth"]["envelope"].size(), env.size());
  EXPECT_EQ(json["with_prior"]["tables"], "paper-misspecified");
  EXPECT_NE(frontier_line(r).find("planners' frontier"), std::string::npos);
}

TEST(MeasureFrontier, RefusesAPriorOfAnotherWorld) {
  const auto prior = semantics::tables_from_graph(semantics::load_preset("paper-misspecified"));
  EnvConfig c = rooms_mismatch(prior);
  c.num_maps = 2;
  semantics::Tables other = prior;
  other.schema.cause_ids[0] = "mud";
  EXPECT_THROW(measure_frontier(c, &other), std::invalid_argument);
  FrontierOptions o;
  o.cell_worths = {};
  EXPECT_THROW(measure_frontier(c, nullptr, o), std::invalid_argument);
}

}  // namespace
}  // namespace fmea::env
