#include "fmea/env/config.hpp"

#include "env_test_util.hpp"
#include "fmea/env/map.hpp"
#include "fmea/env/scripted.hpp"
#include "fmea/env/vec_env.hpp"
#include "fmea/env/world.hpp"
#include "fmea/semantics/json_io.hpp"
#include "fmea/semantics/presets.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <filesystem>
#include <functional>
#include <limits>

namespace fmea::env {
namespace {

using ::testing::HasSubstr;

std::string problem(const EnvConfig& c) {
  std::string error;
  EXPECT_FALSE(c.is_valid(&error));
  return error;
}

std::string invalid_argument(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  ADD_FAILURE() << "expected std::invalid_argument";
  return "";
}

TEST(EnvConfig, DefaultsAreThePapersAndValid) {
  EnvConfig c;
  std::string error;
  EXPECT_TRUE(c.is_valid(&error)) << error;
  EXPECT_EQ(c.width, 20);
  EXPECT_EQ(c.height, 20);
  EXPECT_EQ(c.num_agents, 5);
  EXPECT_EQ(c.r_obs, 4);
  EXPECT_EQ(c.r_com, 5);
  EXPECT_EQ(c.t_max, 2500);
  EXPECT_DOUBLE_EQ(c.coverage_threshold, 0.90);
  EXPECT_DOUBLE_EQ(c.event_probability, 0.5);
  EXPECT_EQ(c.map_seed_base, 123u);
  EXPECT_EQ(c.num_maps, 20);
  EXPECT_EQ(c.truth.schema.name, "paper-true");
  EXPECT_EQ(observation_layout(c).view, 9);
}

// A regions config writes the JSON it wrote before the layouts existed: VecEnv::load_state
// compares that text, and checkpoints saved then (env.bin) must still load. Rooms configs carry
// their layout and settings, and read back the same.
TEST(EnvConfig, RegionsJsonIsAsBeforeTheLayoutsAndRoomsRoundTrip) {
  const auto regions = nlohmann::json::parse(env_config_to_json(EnvConfig{}));
  EXPECT_FALSE(regions.contains("layout"));
  EXPECT_FALSE(regions.contains("rooms"));
  EXPECT_FALSE(regions.contains("frontier_features"));
  EnvConfig frontier;
  frontier.frontier_features = true;
  EXPECT_TRUE(env_config_from_json(env_config_to_json(frontier)).frontier_features);
  EnvConfig rooms;
  rooms.layout = MapLayout::kRooms;
  rooms.rooms.columns = 3;
  rooms.rooms.rows = 1;
  const std::string text = env_config_to_json(rooms);
  EXPECT_EQ(nlohmann::json::parse(text)["layout"], "rooms");
  const EnvConfig back = env_config_from_json(text);
  EXPECT_EQ(back.layout, MapLayout::kRooms);
  EXPECT_EQ(back.rooms.columns, 3);
  EXPECT_EQ(env_config_to_json(back), text);
  // A VecEnv of a regions world loads a state whose config text has no layout keys.
  VecEnv a(EnvConfig{}, 2, 7);
  const auto state = a.save_state();
  VecEnv b(EnvConfig{}, 2, 7);
  EXPECT_NO_THROW(b.load_state(state));
}

TEST(EnvConfig, RejectsNoAgents) {
  EnvConfig c;
  c.num_agents = 0;
  EXPECT_THAT(problem(c), HasSubstr("num_agents = 0, expected >= 1"));
  EXPECT_THAT(invalid_argument([&] { CoverageWorld w(c); }),
              HasSubstr("invalid EnvConfig: num_agents = 0"));
  EXPECT_THAT(invalid_argument([&] { VecEnv v(c, 2, 0); }), HasSubstr("num_agents = 0"));
}

TEST(EnvConfig, RejectsMapSmallerThanTheView) {
  EnvConfig c;
  c.width = 8;  // view is 9x9
  EXPECT_THAT(problem(c), HasSubstr("8x20 map is smaller than the agent's view of 9x9"));
  c.width = 20;
  c.height = 5;
  c.r_obs = 3;
  EXPECT_THAT(problem(c), HasSubstr("20x5 map is smaller than the agent's view of 7x7"));
  c.r_obs = 2;
  std::string error;
  EXPECT_TRUE(c.is_valid(&error)) << error;
}

TEST(EnvConfig, RejectsDensityOutsideTheUnitInterval) {
  for (double d : {-0.1, 1.5, std::nan("")}) {
    EnvConfig c;
    c.density = d;
    EXPECT_THAT(problem(c), HasSubstr("density = ")) << d;
    EXPECT_THAT(problem(c), HasSubstr("expected a fraction in [0, 1]"));
  }
}

TEST(EnvConfig, RejectsMoreAgentsThanSafeCells) {
  EnvConfig c;
  c.width = c.height = 10;
  c.r_obs = 2;
  c.density = 0.6;
  c.num_agents = 41;
  EXPECT_THAT(problem(c), HasSubstr("num_agents = 41 exceeds the 40 safe cells of a 10x10 map"));
  c.num_agents = 40;
  std::string error;
  EXPECT_TRUE(c.is_valid(&error)) << error;
}

TEST(EnvConfig, RejectsOtherBadValuesNamingThem) {
  auto with = [](const std::function<void(EnvConfig&)>& edit) {
    EnvConfig c;
    edit(c);
    return problem(c);
  };
  EXPECT_THAT(with([](EnvConfig& c) { c.t_max = 0; }), HasSubstr("t_max = 0"));
  EXPECT_THAT(with([](EnvConfig& c) { c.coverage_threshold = 0.0; }),
              HasSubstr("coverage_threshold = 0, expected in (0, 1]"));
  EXPECT_THAT(with([](EnvConfig& c) { c.event_probability = 1.2; }),
              HasSubstr("event_probability = 1.2"));
  EXPECT_THAT(with([](EnvConfig& c) { c.observation_noise = -0.5; }),
              HasSubstr("observation_noise = -0.5"));
  EXPECT_THAT(with([](EnvConfig& c) { c.actuation_noise = 2; }), HasSubstr("actuation_noise = 2"));
  EXPECT_THAT(with([](EnvConfig& c) { c.r_com = 0; }), HasSubstr("r_com = 0"));
  EXPECT_THAT(with([](EnvConfig& c) { c.effects.delay_steps = -1; }),
              HasSubstr("effects.delay_steps = -1"));
  EXPECT_THAT(with([](EnvConfig& c) { c.effects.damage_failure_probability = 3; }),
              HasSubstr("damage_failure_probability = 3"));
  EXPECT_THAT(with([](EnvConfig& c) { c.diagnostic.mode_accuracy = 1.5; }),
              HasSubstr("diagnostic: mode_accuracy = 1.5"));
  EXPECT_THAT(with([](EnvConfig& c) { c.effect_kinds = {EffectKind::kDelay}; }),
              HasSubstr("effect_kinds has 1 entries, expected 4"));
  EXPECT_THAT(with([](EnvConfig& c) { c.num_maps = 0; }), HasSubstr("num_maps = 0"));
  EXPECT_THAT(with([](EnvConfig& c) { c.cluster_max = 2; }),
              HasSubstr("cluster_max = 2, expected >= cluster_min = 4"));
  EXPECT_THAT(with([](EnvConfig& c) { c.truth.w_cm(0, 0) += 0.5; }), HasSubstr("truth tables: "));
  EXPECT_THAT(with([](EnvConfig& c) {
                c.width = 9;
                c.height = 40;
                c.density = 0.0;
                c.num_agents = 100;
              }),
              HasSubstr("start region of 10x10 cells, which does not fit in the 9x40 grid"));
}

// Values that pass their own range check but overflow or exhaust what is derived from them
// (issue 30): refused by name before anything is computed or allocated.
TEST(EnvConfig, RefusesSizesDerivedFromCheckedValuesBeforeAllocating) {
  auto with = [](const std::function<void(EnvConfig&)>& edit) {
    EnvConfig c;
    edit(c);
    return problem(c);
  };
  // 2 r_obs + 1 overflowed int (SIGSEGV in headroom, eval, train and Python's VecEnv).
  EXPECT_THAT(with([](EnvConfig& c) { c.r_obs = std::numeric_limits<int>::max(); }),
              HasSubstr("smaller than the agent's view of 4294967295x4294967295 cells"));
  // r_com^2 overflowed int.
  EXPECT_THAT(with([](EnvConfig& c) { c.r_com = 1 << 20; }),
              HasSubstr("r_com = 1048576, expected 1 to 8192"));
  EXPECT_THAT(with([](EnvConfig& c) { c.width = c.height = 5000; }),
              HasSubstr("5000x5000 map is larger than the supported 4096x4096"));
  // A map set too large to hold, and a regions map too large to generate in reasonable time.
  EXPECT_THAT(with([](EnvConfig& c) { c.num_maps = 1 << 30; }),
              HasSubstr("num_maps = 1073741824 maps of 20x20 cells are 429496729600 cells"));
  EXPECT_THAT(with([](EnvConfig& c) { c.width = c.height = 512; }),
              HasSubstr("expected at most 256x256 for the regions layout"));
  // The rooms layout generates large maps quickly, so it keeps the larger limit.
  EnvConfig rooms;
  rooms.layout = MapLayout::kRooms;
  rooms.width = rooms.height = 4096;
  rooms.num_maps = 1;
  std::string error;
  EXPECT_TRUE(rooms.is_valid(&error)) << error;
  MapSpec spec = map_spec(rooms);
  spec.num_start_cells = std::numeric_limits<int>::max();
  EXPECT_FALSE(spec.is_valid(&error));
  EXPECT_THAT(error, HasSubstr("num_start_cells = 2147483647, expected 1 to 16777216"));
}

TEST(VecEnv, RefusesBuffersBeyondItsMemoryLimitBeforeAllocating) {
  EnvConfig c;
  c.layout = MapLayout::kRooms;
  c.width = c.height = 256;
  c.num_agents = 255;
  c.r_obs = 127;  // a 255x255 view: about 2.3 MB of floats per agent and copy
  c.num_maps = 1;
  std::string error;
  ASSERT_TRUE(c.is_valid(&error)) << error;
  // 4 x 255 x 2 copies x 9 x 255 x 255 floats of views alone are 4.4 GiB.
  const std::string refused = invalid_argument([&] { VecEnv v(c, 4, 0); });
  EXPECT_THAT(refused, HasSubstr("VecEnv: 4 envs x 255 agents need "));
  EXPECT_THAT(refused, HasSubstr(" MiB of observation and state buffers (9 x 255 x 255 floats "
                                 "per view, 8 x 256 x 256 per state), more than the 4096 MiB "
                                 "limit"));
  // The same world with a view of 21x21 cells fits.
  c.r_obs = 10;
  VecEnv small_view(c, 4, 0);
  EXPECT_EQ(small_view.num_envs(), 4);
}

TEST(VecEnv, EpisodeSeedRefusesNegativeEpisodeIds) {
  EnvConfig c;
  c.width = c.height = 10;
  c.num_agents = 2;
  VecEnv v(c, 1, 3);
  EXPECT_THROW(v.episode_seed(-1), std::out_of_range);
  EXPECT_EQ(v.episode_seed(0), VecEnv(c, 1, 3).episode_seed(0));
}

TEST(EnvConfig, ChecksExplicitMaps) {
  EnvConfig c = testing::hand_config({"....", ".1..", "...."}, {{0, 0}, {1, 0}},
                                     testing::one_effect_tables());
  std::string error;
  EXPECT_TRUE(c.is_valid(&error)) << error;
  c.num_agents = 3;
  EXPECT_THAT(problem(c), HasSubstr("maps[0] has 2 start cells, fewer than num_agents = 3"));
  c.num_agents = 2;
  c.width = 5;
  EXPECT_THAT(problem(c), HasSubstr("maps[0] is 4x3, expected the config's 5x3"));
  c.width = 4;
  auto set = std::make_shared<MapSet>(*c.maps);
  set->maps[0].num_causes = 9;
  set->maps[0].hazard[5] = 9;
  c.maps = set;
  EXPECT_THAT(problem(c), HasSubstr("has 9 hazard classes but the truth tables have 4 causes"));
  set->maps[0].hazard[5] = 0;
  set->maps[0].num_causes = 4;
  set->maps[0].start_cells = {{1, 1}, {0, 0}};
  set->maps[0].hazard[5] = 1;
  EXPECT_THAT(problem(c), HasSubstr("start cell (1, 1) is a hazard of class 1, expected safe"));
}

TEST(EnvConfig, EffectKindsComeFromTheEffectIds) {
  EnvConfig c;
  const auto kinds = c.resolved_effect_kinds();
  ASSERT_EQ(kinds.size(), 4u);
  EXPECT_EQ(kinds[*c.truth.schema.effect_index("delay")], EffectKind::kDelay);
  EXPECT_EQ(kinds[*c.truth.schema.effect_index("coverage_loss")], EffectKind::kCoverageLoss);
  EXPECT_EQ(kinds[*c.truth.schema.effect_index("damage")], EffectKind::kDamage);
  EXPECT_EQ(kinds[*c.truth.schema.effect_index("abort")], EffectKind::kAbort);
  EXPECT_EQ(effect_kind_for_id("melt"), EffectKind::kNone);
  EXPECT_EQ(parse_effect_kind("abort"), EffectKind::kAbort);
  EXPECT_THAT(invalid_argument([] { parse_effect_kind("explode"); }),
              HasSubstr("unknown effect kind 'explode'"));
}

TEST(EnvConfig, DensityNamesAndNumbers) {
  EXPECT_DOUBLE_EQ(parse_density("low"), 0.10);
  EXPECT_DOUBLE_EQ(parse_density("medium"), 0.20);
  EXPECT_DOUBLE_EQ(parse_density("high"), 0.30);
  EXPECT_DOUBLE_EQ(parse_density("0.35"), 0.35);
  EXPECT_THAT(invalid_argument([] { parse_density("1.5"); }),
              HasSubstr("density = 1.5, expected a fraction in [0, 1]"));
  EXPECT_THAT(invalid_argument([] { parse_density("dense"); }),
              HasSubstr("'dense' is not low, medium, high or a number"));
  EXPECT_EQ(density_name(kHighDensity), "high");
  EXPECT_EQ(density_name(0.25), "0.25");
}

TEST(EnvConfig, HeldOutSeedBasesAreDisjointFromTraining) {
  EXPECT_EQ(held_out_seed_base(0), 1'000'000u);
  EXPECT_EQ(held_out_seed_base(2), 3'000'000u);
  EXPECT_GT(held_out_seed_base(0), kTrainingSeedBase + kTrainingMapCount);
  EXPECT_THROW(held_out_seed_base(-1), std::invalid_argument);
}

TEST(EnvConfigJson, RoundTripsEveryField) {
  EnvConfig c;
  c.width = 15;
  c.height = 12;
  c.num_agents = 3;
  c.r_obs = 3;
  c.r_com = 4;
  c.t_max = 300;
  c.coverage_threshold = 0.8;
  c.terminate_on_coverage = false;
  c.density = kHighDensity;
  c.map_seed_base = held_out_seed_base(1);
  c.num_maps = 7;
  c.cluster_min = 2;
  c.cluster_max = 9;
  c.randomize_starts = false;
  c.event_probability = 0.25;
  c.effects = {5, 7, 0.4, false};
  c.diagnostic.mode_accuracy = 0.7;
  c.diagnostic.effect_observed = 0.5;
  c.observation_noise = 0.1;
  c.actuation_noise = 0.05;
  c.normalize_reward = true;
  c.effect_kinds = {EffectKind::kNone, EffectKind::kDelay, EffectKind::kDamage, EffectKind::kAbort};
  const std::string text = env_config_to_json(c);
  EXPECT_THAT(text, HasSubstr("\"truth\": \"paper-true\""));
  EXPECT_THAT(text, HasSubstr("\"density\": \"high\""));
  const EnvConfig back = env_config_from_json(text);
  EXPECT_EQ(env_config_to_json(back), text);
  EXPECT_EQ(back.width, 15);
  EXPECT_EQ(back.map_seed_base, 2'000'000u);
  EXPECT_EQ(back.effects.coverage_loss_steps, 7);
  EXPECT_FALSE(back.effects.abort_removes_agent);
  EXPECT_EQ(back.effect_kinds, c.effect_kinds);
  EXPECT_DOUBLE_EQ(back.diagnostic.mode_accuracy, 0.7);
  EXPECT_TRUE(back.normalize_reward);
}

TEST(EnvConfigJson, InlineTruthAndMapsRoundTrip) {
  EnvConfig c = testing::hand_config({"....", ".1..", "..4."}, {{0, 0}, {1, 0}},
                                     testing::one_effect_tables());
  const std::string text = env_config_to_json(c);
  EXPECT_THAT(text, HasSubstr("\"c_delay\""));
  const EnvConfig back = env_config_from_json(text, "inline.json");
  ASSERT_TRUE(back.maps);
  ASSERT_EQ(back.maps->size(), 1);
  EXPECT_EQ((*back.maps)[0].hazard, (*c.maps)[0].hazard);
  EXPECT_EQ((*back.maps)[0].start_cells, (*c.maps)[0].start_cells);
  EXPECT_EQ(back.truth.schema, c.truth.schema);
  EXPECT_EQ(back.truth.w_cm, c.truth.w_cm);
  EXPECT_EQ(env_config_to_json(back), text);
}

TEST(EnvConfigJson, ErrorsNameTheKeyAndSource) {
  EXPECT_THAT(invalid_argument([] { env_config_from_json("{\"widht\": 3}", "a.json"); }),
              HasSubstr("a.json: unknown key 'widht' (expected one of"));
  EXPECT_THAT(invalid_argument([] { env_config_from_json("{\"width\": \"big\"}", "a.json"); }),
              HasSubstr("a.json: \"width\" must be an integer in [-2147483648, 2147483647], got \"big\""));
  EXPECT_THAT(invalid_argument([] { env_config_from_json("{\"num_agents\": 0}", "a.json"); }),
              HasSubstr("a.json: num_agents = 0, expected >= 1"));
  EXPECT_THAT(invalid_argument([] { env_config_from_json("{\"truth\": \"no-such\"}", "a.json"); }),
              HasSubstr("a.json: \"truth\""));
  EXPECT_THAT(invalid_argument([] {
                env_config_from_json("{\"effects\": {\"delay\": 3}}", "a.json");
              }),
              HasSubstr("a.json: effects: unknown key 'delay'"));
  EXPECT_THAT(invalid_argument([] {
                env_config_from_json("{\"effect_kinds\": {\"melt\": \"delay\"}}", "a.json");
              }),
              HasSubstr("'melt' is not an effect of the truth tables"));
  EXPECT_THAT(invalid_argument([] { env_config_from_json("{\"width\": 3", "a.json"); }),
              HasSubstr("a.json:1:12: malformed JSON"));
  const EnvConfig c = env_config_from_json(
      "{\"truth\": \"paper-misspecified\", \"density\": \"low\", \"num_agents\": 3}");
  EXPECT_EQ(c.truth.schema.name, "paper-misspecified");
  EXPECT_DOUBLE_EQ(c.density, kLowDensity);
}

TEST(EnvConfigJson, LoadsAFileWithMapsBesideIt) {
  const auto dir = std::filesystem::temp_directory_path() / "fmea_env_config_test";
  std::filesystem::create_directories(dir);
  MapSet set;
  set.name = "two";
  set.maps.push_back(map_from_rows({"......", "..11..", "......"}, 6, {{0, 0}, {5, 2}}));
  set.maps.push_back(map_from_rows({"..2...", "..2...", "......"}, 6, {{0, 0}, {5, 2}}));
  save_map_set(set, (dir / "maps.json").string());
  semantics::write_file_atomic((dir / "env.json").string(),
                               R"({"maps": "maps.json", "width": 6, "height": 3, "num_agents": 2,
                                   "r_obs": 1, "observation_noise": 0.05})");
  const EnvConfig c = load_env_config((dir / "env.json").string());
  ASSERT_TRUE(c.maps);
  EXPECT_EQ(c.maps->maps, set.maps);
  EXPECT_DOUBLE_EQ(c.observation_noise, 0.05);
  CoverageWorld w(c);
  w.reset(0);
  EXPECT_EQ(w.map().at(2, 1), 1);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace fmea::env

namespace fmea::env {
namespace {

TEST(EnvConfigJson, StrictReaderRefusesDuplicatesWrappingAndDepth) {
  EXPECT_THAT(invalid_argument([] {
                env_config_from_json("{\"t_max\": 10,\n \"t_max\": 20}", "a.json");
              }),
              HasSubstr("a.json:2:8: duplicate key \"t_max\""));
  // 2^32 + 2 must not wrap to 2 agents; -1 must not become 2^64 - 1.
  EXPECT_THAT(invalid_argument([] { env_config_from_json("{\"num_agents\": 4294967298}", "a.json"); }),
              HasSubstr("\"num_agents\" must be an integer in [-2147483648, 2147483647], got "
                        "4294967298"));
  EXPECT_THAT(invalid_argument([] { env_config_from_json("{\"map_seed_base\": -1}", "a.json"); }),
              HasSubstr("\"map_seed_base\" must be an integer in [0, 2^64 - 1], got -1"));
  EXPECT_THAT(invalid_argument([] { env_config_from_json("{\"t_max\": 1e400}", "a.json"); }),
              HasSubstr("a.json:1:"));
  // Deep nesting under a key whose value is printed in errors, and inside an inline truth graph:
  // refused at the limit, never dump()ed.
  const std::string deep = std::string(100000, '[') + std::string(100000, ']');
  EXPECT_THAT(invalid_argument([&] { env_config_from_json("{\"width\": " + deep + "}", "a.json"); }),
              HasSubstr("nested deeper than 64"));
  EXPECT_THAT(invalid_argument([&] {
                env_config_from_json("{\"truth\": {\"name\": " + deep + "}}", "a.json");
              }),
              HasSubstr("nested deeper than 64"));
  // A container in a scalar field is described, not printed.
  EXPECT_THAT(invalid_argument([] { env_config_from_json("{\"width\": [[1, 2], 3]}", "a.json"); }),
              HasSubstr("got an array of 2 entries"));
  EXPECT_THAT(invalid_argument([] { env_config_from_json(std::string("{}\0x", 4), "a.json"); }),
              HasSubstr("a.json:1:3: NUL byte"));
}

TEST(EnvConfigJson, LoadRefusesNonRegularFiles) {
  EXPECT_THAT(invalid_argument([] { load_env_config("/dev/zero"); }),
              HasSubstr("/dev/zero: is a character device"));
  EXPECT_THAT(invalid_argument([] { load_map_set("/dev/zero"); }),
              HasSubstr("/dev/zero: is a character device"));
}

TEST(EnvConfigJson, RoomsLayoutRoundTripsWithItsDoorwaySetting) {
  const EnvConfig random = env_config_from_json(
      "{\"layout\": \"rooms\", \"width\": 10, \"height\": 10, \"num_agents\": 3,"
      " \"rooms\": {\"columns\": 2, \"rows\": 1, \"band\": 3, \"doorways\": 2,"
      " \"doorway_causes\": \"random\"}}");
  EXPECT_EQ(random.layout, MapLayout::kRooms);
  EXPECT_EQ(random.rooms.rows, 1);
  EXPECT_TRUE(random.rooms.doorway_pairs.empty());
  EXPECT_EQ(env_config_to_json(env_config_from_json(env_config_to_json(random))),
            env_config_to_json(random));
  EXPECT_THAT(env_config_to_json(random), HasSubstr("\"doorway_causes\": \"random\""));

  // The mismatch setting is resolved against the truth into explicit pairs, written by id:
  // ranked by the expected true risk of a crossing (dwell) by default, by w_k with "step".
  const auto truth = paper_true_tables();
  const auto prior = semantics::tables_from_graph(semantics::load_preset("paper-misspecified"));
  const EnvConfig by_step = env_config_from_json(
      "{\"layout\": \"rooms\", \"rooms\": {\"doorway_causes\": {\"mismatch\": "
      "\"paper-misspecified\", \"rank_by\": \"step\"}}}");
  EXPECT_EQ(by_step.rooms.doorway_pairs, mismatched_cause_pairs(truth, prior));
  EXPECT_EQ(by_step.rooms.doorway_pairs.size(), 9u);
  const EnvConfig mismatch = env_config_from_json(
      "{\"layout\": \"rooms\", \"rooms\": {\"doorway_causes\": {\"mismatch\": "
      "\"paper-misspecified\"}}}");
  EXPECT_EQ(mismatch.rooms.doorway_pairs,
            mismatched_cause_pairs(crossing_prices(mismatch, truth, CrossingCost::kExpectedDwell),
                                   crossing_prices(mismatch, prior, CrossingCost::kExpectedDwell)));
  EXPECT_EQ(mismatch.rooms.doorway_pairs.size(), 5u);
  const std::string text = env_config_to_json(mismatch);
  EXPECT_EQ(nlohmann::json::parse(text)["rooms"]["doorway_causes"][0],
            nlohmann::json::array({"slippery_terrain", "obstacle_dense_corridor"}));
  const EnvConfig back = env_config_from_json(text);
  EXPECT_EQ(back.rooms.doorway_pairs, mismatch.rooms.doorway_pairs);
  EXPECT_EQ(env_config_to_json(back), text);

  const EnvConfig pairs = env_config_from_json(
      "{\"rooms\": {\"doorway_causes\": [[\"low_battery\", \"slippery_terrain\"]]}}");
  EXPECT_EQ(pairs.rooms.doorway_pairs, (std::vector<CausePair>{{5, 0}}));
  EXPECT_EQ(pairs.layout, MapLayout::kRegions);  // the default, rooms settings unused
}

TEST(EnvConfigJson, RefusesBadLayoutValuesNamingTheField) {
  const auto error = [](const std::string& text) {
    return invalid_argument([&] { env_config_from_json(text, "w.json"); });
  };
  EXPECT_THAT(error("{\"layout\": \"maze\"}"),
              HasSubstr("w.json: \"layout\": unknown layout 'maze', expected regions or rooms"));
  EXPECT_THAT(error("{\"layout\": 2}"), HasSubstr("w.json: \"layout\" must be"));
  EXPECT_THAT(error("{\"layout\": \"rooms\", \"rooms\": {\"band\": 1}}"), HasSubstr("w.json: rooms.band = 1, expected 2"));
  EXPECT_THAT(error("{\"layout\": \"rooms\", \"rooms\": {\"columns\": 0}}"),
              HasSubstr("w.json: rooms.columns = 0, expected >= 1"));
  EXPECT_THAT(error("{\"layout\": \"rooms\", \"rooms\": {\"columns\": 1, \"rows\": 1}}"),
              HasSubstr("expected columns * rows >= 2"));
  EXPECT_THAT(error("{\"layout\": \"rooms\", \"rooms\": {\"doorways\": 7}}"),
              HasSubstr("w.json: rooms.doorways = 7, expected 1 to 6"));
  EXPECT_THAT(error("{\"layout\": \"rooms\", \"rooms\": {\"door\": 2}}"), HasSubstr("w.json: rooms: unknown key 'door'"));
  EXPECT_THAT(error("{\"layout\": \"rooms\", \"rooms\": {\"rows\": 1.5}}"), HasSubstr("w.json: rooms: \"rows\" must be an integer"));
  EXPECT_THAT(error("{\"layout\": \"rooms\", \"rooms\": {\"doorway_causes\": \"sometimes\"}}"),
              HasSubstr("w.json: rooms.doorway_causes: 'sometimes', expected \"random\""));
  EXPECT_THAT(error("{\"layout\": \"rooms\", \"rooms\": {\"doorway_causes\": [[\"low_battery\", \"fog\"]]}}"),
              HasSubstr("w.json: rooms.doorway_causes[0]: 'fog' is not a cause of the truth tables"));
  EXPECT_THAT(error("{\"layout\": \"rooms\", \"rooms\": {\"doorway_causes\": [[\"low_battery\"]]}}"),
              HasSubstr("rooms.doorway_causes[0]: expected a pair of cause ids"));
  EXPECT_THAT(error("{\"layout\": \"rooms\", \"rooms\": {\"doorway_causes\": [[\"low_battery\", \"low_battery\"]]}}"),
              HasSubstr("rooms.doorway_causes[0]: both doorways of a pair have cause 5"));
  EXPECT_THAT(error("{\"layout\": \"rooms\", \"rooms\": {\"doorways\": 3, \"doorway_causes\": [[\"low_battery\", "
                    "\"loose_gravel\"]]}}"),
              HasSubstr("cause pairs need rooms.doorways = 2, got 3"));
  EXPECT_THAT(error("{\"layout\": \"rooms\", \"rooms\": {\"doorway_causes\": {\"mismatch\": \"paper-true\"}}}"),
              HasSubstr("the prior ranks no two causes the wrong way"));
  EXPECT_THAT(error("{\"layout\": \"rooms\", \"rooms\": {\"doorway_causes\": {\"mismatch\": \"paper-misspecified\", "
                    "\"rank_by\": \"often\"}}}"),
              HasSubstr("rooms.doorway_causes: rank_by: unknown crossing cost 'often', expected "
                        "step or dwell"));
  EXPECT_THAT(error("{\"layout\": \"rooms\", \"rooms\": {\"doorway_causes\": {\"mismatch\": \"paper-misspecified\", "
                    "\"by\": \"step\"}}}"),
              HasSubstr("rooms.doorway_causes: unknown key 'by'"));
  EXPECT_THAT(error("{\"layout\": \"rooms\", \"rooms\": {\"doorway_causes\": {\"mismatch\": \"no-such-prior\"}}}"),
              HasSubstr("w.json: rooms.doorway_causes: mismatch:"));
  // A regions world does not use the rooms settings, so they do not make it invalid ...
  EnvConfig one_cause;
  one_cause.truth = testing::one_effect_tables();
  one_cause.rooms.doorways = 5;  // more than its 4 causes
  EXPECT_TRUE(one_cause.is_valid(nullptr));
  one_cause.layout = MapLayout::kRooms;  // ... a rooms world does
  EXPECT_THAT(problem(one_cause), HasSubstr("rooms.doorways = 5, expected 1 to 4"));
  EXPECT_THAT(error("{\"layout\": \"rooms\", \"width\": 9, \"height\": 9, \"rooms\": "
                    "{\"columns\": 3}}"),
              HasSubstr("rooms: a width of 9 cells with 3 room(s) and bands of 3 leaves rooms "
                        "narrower than 3 cells"));
}

}  // namespace
}  // namespace fmea::env
