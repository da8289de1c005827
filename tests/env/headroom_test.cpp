// measure_headroom (headroom.hpp): what it measures on today's regions layout and on rooms, and
// that its numbers are the plans' own episodes.
#include "fmea/env/headroom.hpp"

#include "env_test_util.hpp"
#include "fmea/env/map.hpp"
#include "fmea/env/world.hpp"
#include "fmea/semantics/presets.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

namespace fmea::env {
namespace {

using ::testing::HasSubstr;

semantics::Tables preset(const char* name) {
  return semantics::tables_from_graph(semantics::load_preset(name));
}

EnvConfig quick(MapLayout layout) { return testing::quick_setting(layout); }

// Today's layout keeps every safe cell reachable through safe cells, and at lambda 50 no hazard
// step is worth its detour, so the prior cannot cost anything there: measured (200 episodes),
// the two plans' true J_risk differ by at most 0.05 per episode. The rooms layout in the mismatch
// setting, measured the same way, has a higher headroom, and a J_risk difference whose 95%
// interval excludes 0 (docs/RESULTS.md, "Semantic headroom", has the numbers: 13.8%, 0.50 +- 0.18).
TEST(Headroom, TodaysLayoutHasNoneAndRoomsInTheMismatchSettingHasSome) {
  const auto prior = preset("paper-misspecified");
  HeadroomOptions options;
  options.episodes_per_map = 10;
  const HeadroomReport regions = measure_headroom(quick(MapLayout::kRegions), prior, options);
  EXPECT_EQ(regions.maps, 20);
  EXPECT_EQ(regions.episodes, 200);
  EXPECT_EQ(regions.crossing_share, 0.0);
  ASSERT_TRUE(regions.headroom.has_value());
  EXPECT_LE(std::abs(regions.j_risk_difference), 0.05);

  EnvConfig rooms = quick(MapLayout::kRooms);
  rooms.rooms.doorway_pairs =
      mismatched_cause_pairs(crossing_prices(rooms, rooms.truth, CrossingCost::kExpectedDwell),
                             crossing_prices(rooms, prior, CrossingCost::kExpectedDwell));
  const HeadroomReport mismatch = measure_headroom(rooms, prior, options);
  EXPECT_GT(mismatch.crossing_share, 0.1);
  EXPECT_EQ(mismatch.doorway_pairs, 5);
  EXPECT_EQ(mismatch.doorway_pairs_mismatched, 5);
  ASSERT_TRUE(mismatch.headroom.has_value());
  EXPECT_GT(*mismatch.headroom, *regions.headroom);
  EXPECT_GT(mismatch.j_risk_difference - mismatch.j_risk_difference_ci95, 0.0);
}

// The report's numbers are those of the two plans' episodes, played as run_reference_episodes
// plays them, and the headroom is their J_risk ratio.
TEST(Headroom, ReportsThePlansOwnEpisodes) {
  EnvConfig c = quick(MapLayout::kRooms);
  c.num_maps = 4;
  const auto prior = preset("paper-misspecified");
  HeadroomOptions options;
  options.episodes_per_map = 2;
  const HeadroomReport r = measure_headroom(c, prior, options);
  ASSERT_EQ(r.episodes, 8);
  OracleRisk with_prior(c, crossing_prices(c, prior, CrossingCost::kExpectedDwell));
  const auto direct = run_reference_episodes(c, 2, options.seed, with_prior);
  ASSERT_EQ(direct.size(), 8u);
  double j = 0.0;
  for (std::size_t e = 0; e < direct.size(); ++e) {
    EXPECT_EQ(r.with_prior.episodes[e].j_risk, direct[e].j_risk);
    EXPECT_EQ(r.with_prior.episodes[e].length, direct[e].length);
    j += direct[e].j_risk;
  }
  EXPECT_NEAR(r.with_prior.j_risk.mean, j / 8.0, 1e-12);
  ASSERT_TRUE(r.headroom.has_value());
  EXPECT_NEAR(*r.headroom,
              (r.with_prior.j_risk.mean - r.with_truth.j_risk.mean) / r.with_prior.j_risk.mean,
              1e-12);
  EXPECT_NEAR(r.j_risk_difference, r.with_prior.j_risk.mean - r.with_truth.j_risk.mean, 1e-12);
  EXPECT_GT(r.j_risk_difference_ci95, 0.0);
  // Hazard entries were counted, and only for hazard classes.
  double entries = 0.0;
  for (double e : r.with_truth.entries) entries += e;
  EXPECT_GT(entries, 0.0);
  EXPECT_EQ(r.with_truth.entries[0], 0.0);

  const nlohmann::json j_report = headroom_to_json(r);
  EXPECT_EQ(j_report["episodes"], 8);
  EXPECT_EQ(j_report["with_prior"]["tables"], "paper-misspecified");
  EXPECT_EQ(j_report["with_truth"]["episodes"].size(), 8u);
  EXPECT_THAT(format_headroom(r), HasSubstr("headroom = (J_prior - J_truth) / J_prior"));
  EXPECT_THAT(headroom_line(r), HasSubstr("semantic headroom"));
}

TEST(Headroom, IsZeroWhenThePriorIsTheTruth) {
  EnvConfig c = quick(MapLayout::kRooms);
  c.num_maps = 5;
  const HeadroomReport r = measure_headroom(c, c.truth);
  ASSERT_TRUE(r.headroom.has_value());
  EXPECT_EQ(*r.headroom, 0.0);
  EXPECT_EQ(r.j_risk_difference, 0.0);
  EXPECT_EQ(r.j_risk_difference_ci95, 0.0);
}

// Another player plays both table sets: one that reads no tables (greedy coverage) plays the
// same episodes twice, so its headroom is 0; the report names it instead of oracle-risk's
// settings. make_player is called with the truth, then the prior.
TEST(Headroom, AnotherPlayerThatReadsNoTablesHasNone) {
  EnvConfig c = quick(MapLayout::kRooms);
  c.num_maps = 3;
  const auto prior = preset("paper-misspecified");
  std::vector<std::string> built;
  const HeadroomReport r =
      measure_headroom(c, prior, {}, "greedy coverage", [&](const semantics::Tables& tables) {
        built.push_back(tables.schema.name);
        return std::make_unique<GreedyCoverage>(c);
      });
  EXPECT_EQ(built, (std::vector<std::string>{"paper-true", "paper-misspecified"}));
  EXPECT_EQ(r.player, "greedy coverage");
  ASSERT_EQ(r.episodes, 3);
  for (int e = 0; e < r.episodes; ++e) {
    EXPECT_EQ(r.with_truth.episodes[e].j_risk, r.with_prior.episodes[e].j_risk);
    EXPECT_EQ(r.with_truth.episodes[e].length, r.with_prior.episodes[e].length);
  }
  EXPECT_EQ(r.with_truth.entries, r.with_prior.entries);
  EXPECT_EQ(r.j_risk_difference, 0.0);
  EXPECT_THAT(format_headroom(r), HasSubstr("played by greedy coverage"));
  EXPECT_THAT(format_headroom(r), ::testing::Not(HasSubstr("lambda")));
  EXPECT_THAT(headroom_line(r), HasSubstr("(greedy coverage true J_risk"));
  EXPECT_EQ(headroom_to_json(r)["player"], "greedy coverage");
  // The planner's own report keeps its settings in the text.
  EXPECT_THAT(format_headroom(measure_headroom(c, prior)), HasSubstr("oracle-risk lambda 50"));
}

// The expected-dwell price is what the world does: a cause whose every failure is a delay, met
// with event_probability 0.5 and delays of 3 steps, keeps an agent that walks straight through
// its cell (1 - 0.5)^-3 = 8 steps there on average; measured over 4,000 walks (standard error
// about 0.1) within 0.5.
TEST(CrossingPrices, ExpectedDwellIsTheMeanStayTheWorldGives) {
  EnvConfig c = testing::hand_config({".1."}, {{0, 0}}, testing::one_effect_tables(), 0);
  ASSERT_EQ(c.effects.delay_steps, 3);
  ASSERT_EQ(c.event_probability, 0.5);
  const std::vector<double> step = crossing_prices(c, c.truth, CrossingCost::kPerStep);
  const std::vector<double> dwell = crossing_prices(c, c.truth, CrossingCost::kExpectedDwell);
  EXPECT_EQ(step, class_risk_weights(c.truth));
  EXPECT_NEAR(dwell[1], 0.1 * 8.0, 1e-9);   // delay: 8 steps
  EXPECT_NEAR(dwell[2], 0.2, 1e-12);        // coverage_loss: no delay, one step
  EXPECT_NEAR(dwell[4], 1.0, 1e-12);        // abort
  EXPECT_EQ(dwell[0], 0.0);

  CoverageWorld world(c);
  const std::vector<int> right{static_cast<int>(Action::kRight)};
  double steps = 0.0;
  const int walks = 4000;
  for (int walk = 0; walk < walks; ++walk) {
    world.reset(static_cast<std::uint64_t>(walk));
    while (world.positions()[0] != Cell{2, 0}) world.step(right);
    steps += world.stats().violations;
  }
  EXPECT_NEAR(steps / walks, 8.0, 0.5);
}

TEST(Headroom, RefusesBadInput) {
  const EnvConfig c = quick(MapLayout::kRooms);
  EXPECT_THROW(measure_headroom(c, testing::one_effect_tables()), std::invalid_argument);
  HeadroomOptions o;
  o.lambda = -1.0;
  EXPECT_THROW(measure_headroom(c, c.truth, o), std::invalid_argument);
  o = {};
  o.episodes_per_map = 0;
  std::string error;
  EXPECT_FALSE(o.is_valid(&error));
  EXPECT_THAT(error, HasSubstr("episodes_per_map = 0"));
}

}  // namespace
}  // namespace fmea::env
