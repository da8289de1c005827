#include "fmea/env/map.hpp"

#include "fmea/semantics/json_io.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <set>

namespace fmea::env {
namespace {

using ::testing::HasSubstr;

MapSpec spec_of(int width, int height, double density) {
  MapSpec s;
  s.width = width;
  s.height = height;
  s.density = density;
  return s;
}

struct Shape {
  int width, height;
};

// Fraction of hazard cells with a 4-neighbour of the same class.
double same_class_neighbour_fraction(const Map& m) {
  int with = 0, hazards = 0;
  for (int y = 0; y < m.height; ++y) {
    for (int x = 0; x < m.width; ++x) {
      const int k = m.at(x, y);
      if (k == 0) continue;
      ++hazards;
      const Cell n[] = {{x, y - 1}, {x, y + 1}, {x - 1, y}, {x + 1, y}};
      for (const Cell& c : n) {
        if (m.inside(c) && m.at(c) == k) {
          ++with;
          break;
        }
      }
    }
  }
  return hazards == 0 ? 1.0 : static_cast<double>(with) / hazards;
}

TEST(GenerateMap, HitsTheDensityKeepsEverySafeCellReachable) {
  const Shape shapes[] = {{10, 10}, {20, 20}, {30, 30}, {15, 25}, {9, 40}};
  const double densities[] = {0.0, kLowDensity, kMediumDensity, kHighDensity, 0.5};
  for (const Shape& s : shapes) {
    for (double d : densities) {
      for (std::uint64_t seed = 1; seed <= 6; ++seed) {
        MapSpec spec;
        spec.width = s.width;
        spec.height = s.height;
        spec.density = d;
        spec.num_start_cells = 5;
        const Map m = generate_map(spec, seed);
        SCOPED_TRACE(::testing::Message() << s.width << "x" << s.height << " d=" << d
                                        << " seed=" << seed);
        EXPECT_EQ(m.check(), "");
        EXPECT_EQ(m.num_hazards(), static_cast<int>(std::lround(d * s.width * s.height)));
        EXPECT_TRUE(all_safe_reachable(m));
        EXPECT_GE(m.start_cells.size(), 5u);
        EXPECT_EQ(m.seed, seed);
        for (std::uint8_t v : m.hazard) EXPECT_LE(v, 6);
      }
    }
  }
}

TEST(GenerateMap, VeryHighDensityStaysConnectedAndReportsWhatItReached) {
  MapSpec spec;
  spec.width = spec.height = 12;
  spec.density = 0.95;
  for (std::uint64_t seed = 0; seed < 5; ++seed) {
    const Map m = generate_map(spec, seed);
    EXPECT_TRUE(all_safe_reachable(m));
    EXPECT_LE(m.num_hazards(), 137);  // at most round(0.95 * 144) and never the 3x3 start region
    EXPECT_GT(m.hazard_fraction(), 0.6);
  }
}

TEST(GenerateMap, HazardsComeInClustersNotSaltAndPepper) {
  MapSpec spec;  // 20x20 medium
  double sum = 0.0;
  const int n = 20;
  for (std::uint64_t seed = 0; seed < n; ++seed) sum += same_class_neighbour_fraction(generate_map(spec, seed));
  // Independently scattered cells of one of 6 classes at density 0.2 would have a same-class
  // neighbour with probability about 1 - (1 - 0.2 / 6)^4 = 0.13.
  EXPECT_GT(sum / n, 0.85);
}

TEST(GenerateMap, EveryCauseAppearsAcrossTheTrainingSet) {
  const MapSet train = training_maps(MapSpec{});
  std::vector<int> count(7, 0);
  for (const Map& m : train.maps) {
    for (auto v : m.hazard) ++count[v];
  }
  for (int k = 1; k <= 6; ++k) EXPECT_GT(count[k], 0) << "class " << k;
}

TEST(GenerateMap, CauseWeightsBiasTheClasses) {
  MapSpec spec;
  spec.cause_weights = {1, 0, 0, 0, 0, 0};
  const Map m = generate_map(spec, 3);
  for (auto v : m.hazard) EXPECT_TRUE(v == 0 || v == 1);
}

TEST(GenerateMap, SameSeedSameMapOtherSeedOtherMap) {
  MapSpec spec;
  EXPECT_EQ(generate_map(spec, 7), generate_map(spec, 7));
  EXPECT_NE(generate_map(spec, 7).fingerprint(), generate_map(spec, 8).fingerprint());
}

TEST(GenerateMap, StartRegionIsASafeSquare) {
  MapSpec spec;
  spec.num_start_cells = 12;  // needs 4x4
  const Map m = generate_map(spec, 11);
  ASSERT_EQ(m.start_cells.size(), 16u);
  const Cell first = m.start_cells.front();
  for (const Cell& c : m.start_cells) {
    EXPECT_EQ(m.at(c), 0);
    EXPECT_LT(c.x - first.x, 4);
    EXPECT_LT(c.y - first.y, 4);
  }
  spec.num_start_cells = 3;
  EXPECT_EQ(generate_map(spec, 11).start_cells.size(), 9u);
}

TEST(GenerateMap, RejectsBadSpecs) {
  MapSpec spec;
  spec.density = 1.2;
  EXPECT_THROW(generate_map(spec, 0), std::invalid_argument);
  spec = MapSpec{};
  spec.width = 5;
  spec.num_start_cells = 30;
  std::string error;
  EXPECT_FALSE(spec.is_valid(&error));
  EXPECT_THAT(error, HasSubstr("30 start cells need a start region of 6x6 cells"));
  spec = MapSpec{};
  spec.cause_weights = {1, 2};
  EXPECT_FALSE(spec.is_valid(&error));
  EXPECT_THAT(error, HasSubstr("cause_weights has 2 entries, expected 6"));
}

TEST(MapSets, TrainingIsTwentyMapsFromSeed123) {
  const MapSet train = training_maps(MapSpec{});
  ASSERT_EQ(train.size(), 20);
  std::set<std::uint64_t> prints;
  for (int i = 0; i < train.size(); ++i) {
    EXPECT_EQ(train[i].seed, 123u + i);
    prints.insert(train[i].fingerprint());
  }
  EXPECT_EQ(prints.size(), 20u);
}

TEST(MapSets, HeldOutSplitsAreDisjoint) {
  for (const MapSpec& spec : {MapSpec{}, spec_of(15, 15, kHighDensity)}) {
    const MapSet train = training_maps(spec);
    const MapSet a = held_out_maps(spec, 0), b = held_out_maps(spec, 1, 30);
    EXPECT_EQ(b.size(), 30);
    std::set<std::uint64_t> seeds, prints;
    for (const MapSet* set : {&train, &a, &b}) {
      for (const Map& m : set->maps) {
        EXPECT_TRUE(seeds.insert(m.seed).second) << "seed " << m.seed << " repeated";
        EXPECT_TRUE(prints.insert(m.fingerprint()).second) << "map of seed " << m.seed;
      }
    }
  }
}

TEST(MapRows, ParseAndPrint) {
  const std::vector<std::string> rows = {"..1", "2.A", "..."};
  const Map m = map_from_rows(rows, 10);
  EXPECT_EQ(m.width, 3);
  EXPECT_EQ(m.height, 3);
  EXPECT_EQ(m.at(2, 0), 1);
  EXPECT_EQ(m.at(0, 1), 2);
  EXPECT_EQ(m.at(2, 1), 10);
  EXPECT_EQ(m.start_cells.size(), 6u);  // every safe cell by default
  EXPECT_EQ(map_to_rows(m), rows);
  try {
    map_from_rows({"...", "..x"}, 6);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), HasSubstr("row 1, column 2: 'x'"));
  }
  EXPECT_THROW(map_from_rows({"...", ".."}, 6), std::invalid_argument);
  EXPECT_THROW(map_from_rows({"..7"}, 6), std::invalid_argument);  // class beyond num_causes
  EXPECT_THROW(map_from_rows({".1."}, 6, {{1, 0}}), std::invalid_argument);  // start on hazard
}

TEST(Reachability, DetectsAnEnclosedPocket) {
  EXPECT_FALSE(all_safe_reachable(
      map_from_rows({"..1..", ".111.", ".1.1.", ".111.", "....."}, 1, {{0, 0}})));
  EXPECT_TRUE(all_safe_reachable(
      map_from_rows({"..1..", ".111.", ".1...", ".111.", "....."}, 1, {{0, 0}})));
  // Two safe regions, one without a start cell.
  EXPECT_FALSE(all_safe_reachable(map_from_rows({"..1..", "..1..", "..1.."}, 1, {{0, 0}})));
  EXPECT_TRUE(all_safe_reachable(map_from_rows({"..1..", "..1..", "..1.."}, 1, {{0, 0}, {4, 2}})));
}

TEST(MapJson, RoundTripsASet) {
  const MapSet set = generate_map_set(spec_of(12, 10, kMediumDensity), 5, 3, "three");
  const semantics::Schema schema = paper_true_tables().schema;
  const std::string text = map_set_to_json(set, &schema);
  EXPECT_THAT(text, HasSubstr("slippery_terrain"));
  const MapSet back = parse_map_set(text, "x.json");
  EXPECT_EQ(back.name, "three");
  ASSERT_EQ(back.size(), 3);
  for (int i = 0; i < 3; ++i) EXPECT_EQ(back[i], set[i]);

  const auto path = std::filesystem::temp_directory_path() / "fmea_env_map_test.json";
  save_map_set(set, path.string());
  EXPECT_EQ(load_map_set(path.string()).maps, set.maps);
  std::filesystem::remove(path);
}

TEST(MapJson, ReadsASingleMapAndReportsErrors) {
  const MapSet one = parse_map_set(
      R"({"width": 3, "height": 2, "hazard": ["..1", "2.."], "start_cells": [[0, 0]]})", "m.json");
  ASSERT_EQ(one.size(), 1);
  EXPECT_EQ(one[0].num_causes, 2);
  EXPECT_EQ(one[0].at(2, 0), 1);
  auto error = [](const std::string& text) {
    try {
      parse_map_set(text, "m.json");
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_THAT(error(R"({"width": 3, "height": 2, "hazard": ["..1", "2.."], "colour": 1})"),
              HasSubstr("m.json: unknown key 'colour'"));
  EXPECT_THAT(error(R"({"width": 4, "height": 2, "hazard": ["..1", "2.."]})"),
              HasSubstr("\"hazard\" is 3x2 but width x height is 4x2"));
  EXPECT_THAT(error(R"({"maps": [{"width": 3, "height": 1, "hazard": [".x."]}]})"),
              HasSubstr("m.json: maps[0]: map rows: row 0, column 1"));
  EXPECT_THAT(error(R"({"width": 3, "height": 1, "hazard": ["..."], "start_cells": [[0]]})"),
              HasSubstr("[x, y] integer pairs"));
  EXPECT_THAT(error("[1, 2"), HasSubstr("m.json:1:6: malformed JSON"));
}

}  // namespace
}  // namespace fmea::env

namespace fmea::env {
namespace {

TEST(MapJson, IntegersAreRangeCheckedAndKeysUnique) {
  auto error = [](const std::string& text) {
    try {
      parse_map_set(text, "m.json");
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  const std::string head = R"({"width": 3, "height": 1, "hazard": ["..."], )";
  // 2^32 would wrap to 0, a cell on the map.
  EXPECT_THAT(error(head + R"("start_cells": [[4294967296, 0]]})"),
              HasSubstr("\"start_cells\"[0] must be an [x, y] pair of integers in"));
  EXPECT_THAT(error(head + R"("seed": -1})"),
              HasSubstr("\"seed\" must be an integer in [0, 2^64 - 1], got -1"));
  EXPECT_THAT(error(R"({"width": 4294967299, "height": 1, "hazard": ["..."]})"),
              HasSubstr("\"width\" must be an integer in"));
  EXPECT_THAT(error(head + R"("seed": 1, "seed": 2})"), HasSubstr("m.json:1:"));
  EXPECT_THAT(error(head + R"("seed": 1, "seed": 2})"), HasSubstr("duplicate key \"seed\""));
  EXPECT_THAT(error(R"({"name": 7, "maps": []})"), HasSubstr("\"name\" must be a string, got 7"));
  EXPECT_THAT(error(head + R"("start_cells": )" + std::string(1000, '[') + std::string(1000, ']') +
                    "}"),
              HasSubstr("nested deeper than 64"));
  EXPECT_EQ(error(head + R"("seed": 18446744073709551615, "start_cells": [[2, 0]]})"), "no error");
}

}  // namespace
}  // namespace fmea::env
