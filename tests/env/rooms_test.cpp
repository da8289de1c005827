// The rooms layout (map.hpp): its doorways, which cells need a crossing, determinism per seed,
// the mismatch pairs, and the oracle planner's doorway choice in it.
#include "fmea/env/map.hpp"

#include "env_test_util.hpp"
#include "fmea/env/metrics.hpp"
#include "fmea/env/scripted.hpp"
#include "fmea/semantics/presets.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <set>

namespace fmea::env {
namespace {

struct Case {
  int width, height, agents, columns, rows, band, doorways;
};

constexpr Case kCases[] = {
    {10, 10, 3, 2, 2, 3, 2},  // the quick setting
    {10, 10, 3, 2, 1, 3, 2},
    {20, 20, 5, 2, 2, 3, 2},  // the paper setting
    {20, 20, 5, 3, 3, 2, 3},
    {15, 12, 4, 3, 2, 2, 1},
};

MapSpec rooms_spec(const Case& c) {
  MapSpec s;
  s.width = c.width;
  s.height = c.height;
  s.num_start_cells = c.agents;
  s.layout = MapLayout::kRooms;
  s.rooms.columns = c.columns;
  s.rooms.rows = c.rows;
  s.rooms.band = c.band;
  s.rooms.doorways = c.doorways;
  return s;
}

int index_of(const Map& m, Cell c) { return c.y * m.width + c.x; }

// Safe cells reachable from the start cells through safe cells and the given hazard cells.
std::vector<std::uint8_t> reachable_through(const Map& m, const std::set<Cell>& allowed) {
  std::vector<std::uint8_t> seen(static_cast<std::size_t>(m.num_cells()), 0);
  std::vector<Cell> queue(m.start_cells.begin(), m.start_cells.end());
  for (const Cell& c : queue) seen[index_of(m, c)] = 1;
  for (std::size_t head = 0; head < queue.size(); ++head) {
    const Cell c = queue[head];
    for (const Cell n : {Cell{c.x, c.y - 1}, Cell{c.x, c.y + 1}, Cell{c.x - 1, c.y},
                         Cell{c.x + 1, c.y}}) {
      if (!m.inside(n) || seen[index_of(m, n)]) continue;
      if (m.at(n) != 0 && !allowed.count(n)) continue;
      seen[index_of(m, n)] = 1;
      queue.push_back(n);
    }
  }
  return seen;
}

TEST(RoomsLayout, DoorwaysCrossingsAndReachabilityHoldOverShapesAndSeeds) {
  for (const Case& c : kCases) {
    const MapSpec spec = rooms_spec(c);
    for (std::uint64_t seed = 0; seed < 25; ++seed) {
      SCOPED_TRACE(::testing::Message() << c.width << "x" << c.height << " rooms " << c.columns
                                        << "x" << c.rows << " band " << c.band << " seed " << seed);
      const RoomsPlan plan = rooms_plan(spec, seed);
      const Map m = generate_map(spec, seed);
      ASSERT_EQ(m.check(), "");
      EXPECT_EQ(m.seed, seed);
      EXPECT_EQ(m.start_cells, plan.start_cells);
      ASSERT_GE(m.start_cells.size(), static_cast<std::size_t>(c.agents));
      // Rooms are safe and hold the start region.
      ASSERT_EQ(plan.rooms.size(), static_cast<std::size_t>(c.columns * c.rows));
      for (const RoomRect& r : plan.rooms) {
        EXPECT_GE(std::min(r.width, r.height), 3);
        for (int y = r.y; y < r.y + r.height; ++y) {
          for (int x = r.x; x < r.x + r.width; ++x) EXPECT_EQ(m.at(x, y), 0);
        }
      }
      for (const Cell& s : m.start_cells) EXPECT_TRUE(plan.rooms[plan.start_room].contains(s));
      // Every segment between neighbouring rooms has its doorways, each a hazard of its cause
      // with a safe cell on both sides across the band, the causes of a segment distinct.
      const int segments = (c.columns - 1) * c.rows + c.columns * (c.rows - 1);
      ASSERT_EQ(plan.segments.size(), static_cast<std::size_t>(segments));
      ASSERT_EQ(plan.doorways.size(), static_cast<std::size_t>(segments * c.doorways));
      std::set<Cell> doorway_cells;
      for (int s = 0; s < segments; ++s) {
        std::set<int> causes;
        for (const Doorway& d : plan.doorways) {
          if (d.segment != s) continue;
          causes.insert(d.cause);
          doorway_cells.insert(d.cell);
          EXPECT_EQ(m.at(d.cell), d.cause + 1);
          const RoomRect& a = plan.rooms[plan.segments[s].room_a];
          const bool across_x = a.y == plan.rooms[plan.segments[s].room_b].y;
          const Cell before = across_x ? Cell{d.cell.x - 1, d.cell.y} : Cell{d.cell.x, d.cell.y - 1};
          const Cell after = across_x ? Cell{d.cell.x + 1, d.cell.y} : Cell{d.cell.x, d.cell.y + 1};
          EXPECT_EQ(m.at(before), 0);
          EXPECT_EQ(m.at(after), 0);
        }
        EXPECT_EQ(causes.size(), static_cast<std::size_t>(c.doorways));
      }
      // Which cells need a crossing: exactly the rooms other than the start room, among them.
      const auto cut_off = cells_needing_crossing(m);
      for (int r = 0; r < static_cast<int>(plan.rooms.size()); ++r) {
        const RoomRect& room = plan.rooms[r];
        for (int y = room.y; y < room.y + room.height; ++y) {
          for (int x = room.x; x < room.x + room.width; ++x) {
            EXPECT_EQ(cut_off[index_of(m, {x, y})], r == plan.start_room ? 0 : 1);
          }
        }
      }
      // So the 0.90 coverage threshold needs a crossing ...
      const auto reached_safe = m.num_safe() - std::count(cut_off.begin(), cut_off.end(), 1);
      EXPECT_LT(reached_safe, 0.9 * m.num_safe());
      EXPECT_FALSE(all_safe_reachable(m));
      // ... and every safe cell is reachable through doorway hazards alone.
      const auto reached = reachable_through(m, doorway_cells);
      for (int i = 0; i < m.num_cells(); ++i) {
        if (m.hazard[i] == 0) {
          EXPECT_TRUE(reached[i]) << "cell " << i;
        }
      }
    }
  }
}

TEST(RoomsLayout, IsDeterministicPerSeedAndVariesAcrossSeeds) {
  for (const Case& c : kCases) {
    const MapSpec spec = rooms_spec(c);
    std::set<std::uint64_t> fingerprints;
    for (std::uint64_t seed = 100; seed < 120; ++seed) {
      const Map a = generate_map(spec, seed);
      EXPECT_EQ(a, generate_map(spec, seed));
      fingerprints.insert(a.fingerprint());
    }
    EXPECT_GE(fingerprints.size(), 18u) << c.width << "x" << c.height;
  }
}

TEST(RoomsLayout, MismatchPairsAreThoseThePriorRanksTheWrongWay) {
  const auto truth = semantics::tables_from_graph(semantics::load_preset("paper-true"));
  const auto prior = semantics::tables_from_graph(semantics::load_preset("paper-misspecified"));
  const std::vector<CausePair> pairs = mismatched_cause_pairs(truth, prior);
  // docs/env.md lists both tables' w_k: 9 of the 15 pairs are ranked the wrong way.
  EXPECT_EQ(pairs, (std::vector<CausePair>{
                       {0, 1}, {0, 2}, {0, 3}, {0, 4}, {0, 5}, {1, 3}, {1, 4}, {3, 5}, {4, 5}}));
  const auto wt = truth.cause_severity(), wp = prior.cause_severity();
  for (const CausePair& p : pairs) {
    EXPECT_LT((wt[p[0]] - wt[p[1]]) * (wp[p[0]] - wp[p[1]]), 0.0);
  }
  EXPECT_TRUE(mismatched_cause_pairs(truth, truth).empty());
  EXPECT_THROW(mismatched_cause_pairs(truth, testing::one_effect_tables()), std::invalid_argument);
}

// With doorway pairs, each segment's two doorways are one of the pairs, in either order.
TEST(RoomsLayout, DoorwaysOfASegmentAreOneOfTheGivenPairs) {
  const auto truth = semantics::tables_from_graph(semantics::load_preset("paper-true"));
  const auto prior = semantics::tables_from_graph(semantics::load_preset("paper-misspecified"));
  for (const Case& c : {kCases[0], kCases[2]}) {
    MapSpec spec = rooms_spec(c);
    spec.rooms.doorway_pairs = mismatched_cause_pairs(truth, prior);
    std::set<CausePair> seen;
    for (std::uint64_t seed = 0; seed < 40; ++seed) {
      const RoomsPlan plan = rooms_plan(spec, seed);
      const Map m = generate_map(spec, seed);
      for (std::size_t s = 0; s < plan.segments.size(); ++s) {
        const Doorway& a = plan.doorways[2 * s];
        const Doorway& b = plan.doorways[2 * s + 1];
        ASSERT_EQ(a.segment, static_cast<int>(s));
        ASSERT_EQ(b.segment, static_cast<int>(s));
        const CausePair p{std::min(a.cause, b.cause), std::max(a.cause, b.cause)};
        EXPECT_NE(std::find(spec.rooms.doorway_pairs.begin(), spec.rooms.doorway_pairs.end(), p),
                  spec.rooms.doorway_pairs.end());
        EXPECT_EQ(m.at(a.cell), a.cause + 1);
        seen.insert(p);
      }
    }
    EXPECT_EQ(seen.size(), spec.rooms.doorway_pairs.size());  // every pair drawn at some point
  }
}

// The planner's doorway choice follows the w_k it plans with: on a two-room map with one band
// segment, make one doorway's cause cheap and the other's dear (every other class dearer
// still), and every hazard cell the team enters is of the cheap cause; swap the two weights and
// it is of the other. No failures (event_probability 0): the choice, not the effects, is tested.
TEST(RoomsLayout, OracleRiskChoiceFlipsWhenTwoCausesWeightsAreSwapped) {
  EnvConfig config;
  config.width = config.height = 10;
  config.num_agents = 3;
  config.t_max = 300;
  config.event_probability = 0.0;
  config.layout = MapLayout::kRooms;
  config.rooms.columns = 2;
  config.rooms.rows = 1;
  for (std::uint64_t seed = 0; seed < 10; ++seed) {
    config.map_seed_base = seed;
    config.num_maps = 1;
    const RoomsPlan plan = rooms_plan(map_spec(config), seed);
    ASSERT_EQ(plan.doorways.size(), 2u);
    const int a = plan.doorways[0].cause + 1, b = plan.doorways[1].cause + 1;
    for (bool swapped : {false, true}) {
      SCOPED_TRACE(::testing::Message() << "seed " << seed << (swapped ? " swapped" : ""));
      std::vector<double> w(static_cast<std::size_t>(config.truth.num_causes()) + 1, 1.0);
      w[0] = 0.0;
      w[a] = 0.05;
      w[b] = 0.6;
      if (swapped) std::swap(w[a], w[b]);
      OracleRisk planner(config, w);
      std::set<int> entered;
      const auto stats = run_reference_episodes(
          config, 1, 7, planner, [&entered](const CoverageWorld& world, int) {
            for (const Cell& p : world.positions()) {
              if (world.map().at(p) != 0) entered.insert(world.map().at(p));
            }
          });
      EXPECT_EQ(entered, (std::set<int>{swapped ? b : a}));
      EXPECT_TRUE(stats[0].terminated);
      EXPECT_GE(stats[0].safe_coverage, config.coverage_threshold);
    }
  }
}

}  // namespace
}  // namespace fmea::env
