#include "fmea/env/map.hpp"

#include "fmea/semantics/json_io.hpp"
#include "fmea/semantics/strict_json.hpp"

#include <nlohmann/json.hpp>

#include <climits>
#include <set>
#include <stdexcept>

namespace fmea::env {

using nlohmann::json;

namespace {

[[noreturn]] void fail(const std::string& where, const std::string& problem) {
  throw std::invalid_argument(where + ": " + problem);
}

void check_keys(const json& j, const std::string& where, const std::set<std::string>& allowed) {
  for (auto it = j.begin(); it != j.end(); ++it) {
    if (!allowed.count(it.key())) {
      std::string list;
      for (const auto& k : allowed) list += (list.empty() ? "" : ", ") + k;
      fail(where, "unknown key '" + it.key() + "' (expected " + list + ")");
    }
  }
}

int get_int(const json& j, const char* key, const std::string& where) {
  if (!j.contains(key)) fail(where, std::string("missing \"") + key + "\"");
  const json& v = j.at(key);
  const auto x = semantics::json_int_in(v, INT_MIN, INT_MAX);
  if (!x) {
    fail(where, std::string("\"") + key + "\" must be an integer in [" + std::to_string(INT_MIN) +
                    ", " + std::to_string(INT_MAX) + "], got " + semantics::describe_json(v));
  }
  return static_cast<int>(*x);
}

}  // namespace

json map_to_json(const Map& map, const semantics::Schema* schema) {
  json j;
  j["width"] = map.width;
  j["height"] = map.height;
  j["num_causes"] = map.num_causes;
  j["seed"] = map.seed;
  j["density"] = map.target_density;
  if (schema && schema->num_causes() >= map.num_causes) {
    j["causes"] = json(std::vector<std::string>(
        schema->cause_ids.begin(), schema->cause_ids.begin() + map.num_causes));
  }
  j["hazard"] = map_to_rows(map);
  json starts = json::array();
  for (const Cell& c : map.start_cells) starts.push_back({c.x, c.y});
  j["start_cells"] = starts;
  return j;
}

Map map_from_json(const json& j, const std::string& where) {
  if (!j.is_object()) fail(where, "a map must be a JSON object");
  check_keys(j, where, {"width", "height", "num_causes", "seed", "density", "causes", "hazard",
                        "start_cells"});
  const int width = get_int(j, "width", where);
  const int height = get_int(j, "height", where);
  if (!j.contains("hazard") || !j["hazard"].is_array()) {
    fail(where, "\"hazard\" must be an array of row strings");
  }
  std::vector<std::string> rows;
  for (const auto& r : j["hazard"]) {
    if (!r.is_string()) fail(where, "\"hazard\" rows must be strings");
    rows.push_back(r.get<std::string>());
  }
  int num_causes = 0;
  if (j.contains("num_causes")) {
    num_causes = get_int(j, "num_causes", where);
  } else if (j.contains("causes") && j["causes"].is_array()) {
    num_causes = static_cast<int>(j["causes"].size());
  } else {
    num_causes = 35;  // read every class, then shrink to the largest present
  }
  if (j.contains("causes")) {
    if (!j["causes"].is_array()) fail(where, "\"causes\" must be an array of cause ids");
    for (const auto& c : j["causes"]) {
      if (!c.is_string()) fail(where, "\"causes\" must be an array of cause ids");
    }
  }
  std::vector<Cell> starts;
  if (j.contains("start_cells")) {
    if (!j["start_cells"].is_array()) fail(where, "\"start_cells\" must be an array of [x, y]");
    const json& cells = j["start_cells"];
    for (std::size_t i = 0; i < cells.size(); ++i) {
      const json& c = cells[i];
      const std::string entry = "\"start_cells\"[" + std::to_string(i) + "]";
      if (!c.is_array() || c.size() != 2) {
        fail(where, "\"start_cells\" entries must be [x, y] integer pairs, got " +
                        semantics::describe_json(c) + " at " + entry);
      }
      // Range first: 2^32 must not become 0. map_from_rows checks the cell is on the map.
      const auto x = semantics::json_int_in(c[0], INT_MIN, INT_MAX);
      const auto y = semantics::json_int_in(c[1], INT_MIN, INT_MAX);
      if (!x || !y) {
        fail(where, entry + " must be an [x, y] pair of integers in [" + std::to_string(INT_MIN) +
                        ", " + std::to_string(INT_MAX) + "], got [" +
                        semantics::describe_json(c[0]) + ", " + semantics::describe_json(c[1]) +
                        "]");
      }
      starts.push_back({static_cast<int>(*x), static_cast<int>(*y)});
    }
    if (starts.empty()) fail(where, "\"start_cells\" is empty");
  }
  Map m;
  try {
    m = map_from_rows(rows, num_causes, starts);
  } catch (const std::invalid_argument& e) {
    fail(where, e.what());
  }
  if (!j.contains("num_causes") && !j.contains("causes")) {
    int largest = 0;
    for (auto v : m.hazard) largest = std::max(largest, int{v});
    m.num_causes = largest;
  }
  if (m.width != width || m.height != height) {
    fail(where, "\"hazard\" is " + std::to_string(m.width) + "x" + std::to_string(m.height) +
                    " but width x height is " + std::to_string(width) + "x" +
                    std::to_string(height));
  }
  if (j.contains("seed")) {
    const auto seed = semantics::json_uint64(j["seed"]);
    if (!seed) {
      fail(where, "\"seed\" must be an integer in [0, 2^64 - 1], got " +
                      semantics::describe_json(j["seed"]));
    }
    m.seed = *seed;
  }
  if (j.contains("density")) {
    if (!j["density"].is_number()) fail(where, "\"density\" must be a number");
    m.target_density = j["density"].get<double>();
  }
  return m;
}

namespace {

// One map laid out for people: scalars on one line, one hazard row per line, start cells on one
// line. `pad` indents every line.
void write_map(std::string& out, const Map& map, const semantics::Schema* schema,
               const std::string& pad) {
  const json j = map_to_json(map, schema);
  out += pad + "{\n";
  out += pad + "  \"width\": " + j["width"].dump() + ", \"height\": " + j["height"].dump() +
         ", \"num_causes\": " + j["num_causes"].dump() + ", \"seed\": " + j["seed"].dump() +
         ", \"density\": " + j["density"].dump() + ",\n";
  if (j.contains("causes")) out += pad + "  \"causes\": " + j["causes"].dump() + ",\n";
  out += pad + "  \"hazard\": [\n";
  for (std::size_t r = 0; r < j["hazard"].size(); ++r) {
    out += pad + "    " + j["hazard"][r].dump() + (r + 1 < j["hazard"].size() ? ",\n" : "\n");
  }
  out += pad + "  ],\n";
  out += pad + "  \"start_cells\": " + j["start_cells"].dump() + "\n";
  out += pad + "}";
}

}  // namespace

std::string map_set_to_json(const MapSet& set, const semantics::Schema* schema) {
  std::string out = "{\n  \"name\": " + json(set.name).dump() + ",\n  \"maps\": [\n";
  for (std::size_t i = 0; i < set.maps.size(); ++i) {
    write_map(out, set.maps[i], schema, "    ");
    out += i + 1 < set.maps.size() ? ",\n" : "\n";
  }
  out += "  ]\n}\n";
  return out;
}

MapSet parse_map_set(const std::string& text, const std::string& source) {
  json j;
  try {
    j = semantics::parse_json_strict(text, source);
  } catch (const semantics::JsonInputError& e) {
    throw std::invalid_argument(e.what());
  }
  MapSet set;
  if (j.is_object() && j.contains("hazard")) {
    set.name = source;
    set.maps.push_back(map_from_json(j, source));
    return set;
  }
  if (!j.is_object() || !j.contains("maps") || !j["maps"].is_array()) {
    fail(source, "expected a map object or {\"name\": ..., \"maps\": [...]}");
  }
  check_keys(j, source, {"name", "maps"});
  if (j.contains("name") && !j["name"].is_string()) {
    fail(source, "\"name\" must be a string, got " + semantics::describe_json(j["name"]));
  }
  set.name = j.value("name", source);
  for (std::size_t i = 0; i < j["maps"].size(); ++i) {
    set.maps.push_back(map_from_json(j["maps"][i], source + ": maps[" + std::to_string(i) + "]"));
  }
  if (set.maps.empty()) fail(source, "\"maps\" is empty");
  return set;
}

MapSet load_map_set(const std::string& path) {
  std::string text;
  try {
    text = semantics::read_input_file(path, kMaxMapFileBytes);
  } catch (const semantics::JsonInputError& e) {
    throw std::invalid_argument(e.what());
  }
  return parse_map_set(text, path);
}

void save_map_set(const MapSet& set, const std::string& path, const semantics::Schema* schema) {
  semantics::write_file_atomic(path, map_set_to_json(set, schema));
}

}  // namespace fmea::env
