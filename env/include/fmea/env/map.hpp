// Maps: the static hazard field H of section II-A, its start cells, the generator and map sets.
//
// Generator (generate_map): a square start region of side max(3, ceil(sqrt(num_start_cells)))
// placed uniformly at random is kept safe; hazard regions are then grown one at a time from a
// random safe seed cell by random frontier expansion to a size drawn uniformly in
// [cluster_min, cluster_max], each region of one class drawn uniformly over the K causes (or by
// `cause_weights`), until round(density * W * H) cells are hazards. A cell becomes a hazard only if
// the safe cells stay 4-connected, so every safe cell is reachable from the start cells through
// safe cells. Regions may touch. If the connectivity rule leaves too few candidates the map ends
// with fewer hazards (Map::hazard_fraction() says how many); for densities up to 0.5 on 10x10 and
// larger maps the target is reached exactly.
//
// Layout `rooms` (generate_map with spec.layout == MapLayout::kRooms, see RoomsLayout in
// config.hpp): the grid is cut into columns x rows rooms by hazard bands `band` cells thick.
// Room sizes along each axis split what the bands leave as evenly as possible, the remainder
// going to rooms drawn at random, then each band moves by -1, 0 or +1 cell (drawn) when both its
// rooms keep the minimum side (the start region's side, and 2 doorways - 1 so that the doorways
// fit apart). Each band segment between two neighbouring rooms gets `doorways` doorways at
// distinct positions along it, at least one band cell apart, each a straight corridor across the
// band that is safe except its middle cell, a hazard of the doorway's cause (distinct causes per
// segment: drawn, or a pair of RoomsLayout::doorway_pairs); the segment's band cells are one cause
// drawn uniformly from those its doorways do not have (any cause if none is left), each square
// where two bands cross one cause drawn uniformly. The start region (as above) lies in a room
// drawn uniformly. So: the safe cells reachable through safe cells are the start room's and its
// corridors' near halves; every other safe cell is reachable from the start through doorway
// hazards alone (one hazard step per doorway); a band crossing elsewhere takes `band` hazard
// steps. `density`, `cluster_*` and `cause_weights` do not apply; Map::target_density is the
// hazard fraction the layout gave.
//
// The generator draws from std::mt19937_64 with its own integer/real conversions, so a seed gives
// the same map with every compiler and standard library.
#pragma once

#include "fmea/env/config.hpp"

#include <nlohmann/json_fwd.hpp>

#include <compare>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace fmea::env {

struct Cell {
  int x = 0;
  int y = 0;
  auto operator<=>(const Cell&) const = default;
};

struct Map {
  int width = 0;
  int height = 0;
  int num_causes = 0;  // K: hazard values are in 0..K
  // Row-major, index y * width + x: 0 safe, k in 1..K a hazard of cause k - 1.
  std::vector<std::uint8_t> hazard;
  // Where agents start (safe, distinct).
  std::vector<Cell> start_cells;
  std::uint64_t seed = 0;       // generator seed (0 for a hand-made map)
  double target_density = 0.0;  // the density asked of the generator

  int at(int x, int y) const { return hazard[static_cast<std::size_t>(y) * width + x]; }
  int at(Cell c) const { return at(c.x, c.y); }
  bool inside(Cell c) const { return c.x >= 0 && c.y >= 0 && c.x < width && c.y < height; }
  int num_cells() const { return width * height; }
  int num_safe() const;
  int num_hazards() const { return num_cells() - num_safe(); }
  double hazard_fraction() const;
  // FNV-1a over size, classes and start cells: equal maps have equal fingerprints.
  std::uint64_t fingerprint() const;
  // Empty string if consistent, else the first problem (sizes, classes > num_causes, start cells
  // outside, on hazards or repeated).
  std::string check() const;
  bool operator==(const Map&) const = default;
};

// A map from text rows, row 0 at the top: '.' safe, '1'..'9' then 'A'..'Z' hazard classes 1..35.
// `starts` default to every safe cell in row-major order. Throws std::invalid_argument naming the
// row and column of a bad character or a ragged row.
Map map_from_rows(const std::vector<std::string>& rows, int num_causes,
                  std::vector<Cell> starts = {});
// The inverse: one string per row.
std::vector<std::string> map_to_rows(const Map& map);
// Character of class k (0 -> '.').
char class_char(int hazard_class);

// The largest side of a generated map of the regions layout: growing regions while keeping every
// safe cell reachable costs a flood fill per cell that is not locally simple, so the time grows
// with the square of the cells (measured on 2 cores: 256x256 at density 0.6 in 26 s, 512x512 in
// 7 minutes). The rooms layout has no such cost and goes to kMaxMapSide.
inline constexpr int kMaxRegionsSide = 256;

struct MapSpec {
  int width = 20;
  int height = 20;
  double density = kMediumDensity;
  int num_causes = 6;
  int num_start_cells = 5;
  int cluster_min = 4;
  int cluster_max = 16;
  std::vector<double> cause_weights;  // K non-negative weights; empty = uniform
  MapLayout layout = MapLayout::kRegions;
  RoomsLayout rooms;  // layout == kRooms

  bool is_valid(std::string* error) const;
};

// The spec of an EnvConfig's generated maps.
MapSpec map_spec(const EnvConfig& config);

// Throws std::invalid_argument if the spec is invalid.
Map generate_map(const MapSpec& spec, std::uint64_t seed);

// True if every safe cell is 4-connected through safe cells to a start cell.
bool all_safe_reachable(const Map& map);
// Per cell (row-major): 1 for the safe cells NOT 4-connected through safe cells to a start cell,
// the cells only a hazard crossing leads to; 0 elsewhere.
std::vector<std::uint8_t> cells_needing_crossing(const Map& map);

// The rooms layout of one seed, before it is painted: what generate_map(spec, seed) draws for a
// kRooms spec (the map is painted from exactly this plan).
struct RoomRect {
  int x = 0, y = 0, width = 0, height = 0;  // top-left cell and size
  bool contains(Cell c) const {
    return c.x >= x && c.y >= y && c.x < x + width && c.y < y + height;
  }
};
struct Doorway {
  Cell cell;         // the doorway's hazard cell (middle of its corridor)
  int cause = 0;     // 0-based cause; the cell's class is cause + 1
  int segment = 0;   // index into RoomsPlan::segments
};
struct BandSegment {
  int room_a = 0, room_b = 0;  // the two rooms it separates (indices into RoomsPlan::rooms)
  int cause = 0;               // 0-based cause of its band cells
};
struct BandCrossing {
  RoomRect rect;   // where a horizontal and a vertical band cross
  int cause = 0;   // 0-based cause of its cells
};
struct RoomsPlan {
  std::vector<RoomRect> rooms;  // row-major over the room grid
  int start_room = 0;
  std::vector<Cell> start_cells;  // the start region, row-major, inside rooms[start_room]
  std::vector<BandSegment> segments;
  std::vector<BandCrossing> crossings;
  std::vector<Doorway> doorways;  // segment by segment
};
// Throws std::invalid_argument unless spec is valid and spec.layout == kRooms.
RoomsPlan rooms_plan(const MapSpec& spec, std::uint64_t seed);

// Pairs (a, b), a < b, of causes that `prior` ranks the wrong way relative to `truth`: w_a < w_b
// under one and w_a > w_b under the other (w = Tables::cause_severity; ties count as neither).
// Throws std::invalid_argument unless both tables have the same cause ids in the same order.
std::vector<CausePair> mismatched_cause_pairs(const semantics::Tables& truth,
                                              const semantics::Tables& prior);
// The same for any per-class prices (index 0 safe, index k cause k - 1, as class_risk_weights
// and crossing_prices give them); both of one length >= 1.
std::vector<CausePair> mismatched_cause_pairs(const std::vector<double>& truth_prices,
                                              const std::vector<double>& prior_prices);

struct MapSet {
  std::string name;  // e.g. "train", "held-out-0", a file name
  std::vector<Map> maps;

  int size() const { return static_cast<int>(maps.size()); }
  const Map& operator[](int i) const { return maps[static_cast<std::size_t>(i)]; }
};

// generate_map(spec, seed_base + i) for i in [0, count).
MapSet generate_map_set(const MapSpec& spec, std::uint64_t seed_base, int count,
                        std::string name = "");
// The 20 training maps (seed base 123).
MapSet training_maps(const MapSpec& spec);
// Held-out split s: `count` maps from held_out_seed_base(s).
MapSet held_out_maps(const MapSpec& spec, int split, int count = kTrainingMapCount);
// The maps an EnvConfig uses: config.maps if set, else generated from its fields.
std::shared_ptr<const MapSet> maps_for(const EnvConfig& config);

// JSON (docs/formats.md, "map"):
//   {"width": 20, "height": 20, "num_causes": 6, "seed": 123, "density": 0.2,
//    "causes": ["slippery_terrain", ...],            optional, names of classes 1..K
//    "hazard": ["..11......", ...],                  rows as in map_from_rows
//    "start_cells": [[3, 4], [3, 5]]}                [x, y]
// A map-set file is {"name": "...", "maps": [map, ...]}; a single map object is read as a set of
// one. Errors name the source, the map index and the field.
nlohmann::json map_to_json(const Map& map, const semantics::Schema* schema = nullptr);
Map map_from_json(const nlohmann::json& json, const std::string& source = "<string>");
std::string map_set_to_json(const MapSet& set, const semantics::Schema* schema = nullptr);
// Read by semantics::parse_json_strict (duplicate keys, NUL bytes, nesting deeper than 64
// refused with the line); integers are range-checked before conversion.
MapSet parse_map_set(const std::string& text, const std::string& source = "<string>");
inline constexpr std::size_t kMaxMapFileBytes = std::size_t{64} << 20;
// Refuses a path that is not a regular file or is larger than kMaxMapFileBytes.
MapSet load_map_set(const std::string& path);
void save_map_set(const MapSet& set, const std::string& path,
                  const semantics::Schema* schema = nullptr);

}  // namespace fmea::env
