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

struct MapSpec {
  int width = 20;
  int height = 20;
  double density = kMediumDensity;
  int num_causes = 6;
  int num_start_cells = 5;
  int cluster_min = 4;
  int cluster_max = 16;
  std::vector<double> cause_weights;  // K non-negative weights; empty = uniform

  bool is_valid(std::string* error) const;
};

// The spec of an EnvConfig's generated maps.
MapSpec map_spec(const EnvConfig& config);

// Throws std::invalid_argument if the spec is invalid.
Map generate_map(const MapSpec& spec, std::uint64_t seed);

// True if every safe cell is 4-connected through safe cells to a start cell.
bool all_safe_reachable(const Map& map);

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
