#include "fmea/env/config.hpp"

#include "fmea/env/map.hpp"
#include "fmea/env/scripted.hpp"
#include "fmea/semantics/json_io.hpp"
#include "fmea/semantics/presets.hpp"
#include "fmea/semantics/strict_json.hpp"

#include <nlohmann/json.hpp>

#include <climits>
#include <filesystem>
#include <functional>
#include <map>
#include <stdexcept>

namespace fmea::env {

using nlohmann::json;

namespace {

[[noreturn]] void fail(const std::string& where, const std::string& problem) {
  throw std::invalid_argument(where + ": " + problem);
}

std::string keys_of(const std::map<std::string, std::function<void(const json&)>>& fields) {
  std::string s;
  for (const auto& [k, f] : fields) s += (s.empty() ? "" : ", ") + k;
  return s;
}

void read_object(const json& j, const std::string& where,
                 const std::map<std::string, std::function<void(const json&)>>& fields) {
  if (!j.is_object()) fail(where, "expected a JSON object, got " + std::string(j.type_name()));
  for (auto it = j.begin(); it != j.end(); ++it) {
    auto f = fields.find(it.key());
    if (f == fields.end()) {
      fail(where, "unknown key '" + it.key() + "' (expected one of " + keys_of(fields) + ")");
    }
    f->second(it.value());
  }
}

using semantics::describe_json;

// Range is checked before conversion: 4294967298 must not become 2.
auto int_field(int& target, const std::string& where, const char* key) {
  return [&target, where, key](const json& v) {
    const auto x = semantics::json_int_in(v, INT_MIN, INT_MAX);
    if (!x) {
      fail(where, std::string("\"") + key + "\" must be an integer in [" +
                      std::to_string(INT_MIN) + ", " + std::to_string(INT_MAX) + "], got " +
                      describe_json(v));
    }
    target = static_cast<int>(*x);
  };
}
auto u64_field(std::uint64_t& target, const std::string& where, const char* key) {
  return [&target, where, key](const json& v) {
    const auto x = semantics::json_uint64(v);
    if (!x) {
      fail(where, std::string("\"") + key + "\" must be an integer in [0, 2^64 - 1], got " +
                      describe_json(v));
    }
    target = *x;
  };
}
// The strict parser refuses numbers that overflow a double, so every number here is finite.
auto real_field(double& target, const std::string& where, const char* key) {
  return [&target, where, key](const json& v) {
    if (!v.is_number()) {
      fail(where, std::string("\"") + key + "\" must be a number, got " + describe_json(v));
    }
    target = v.get<double>();
  };
}
auto bool_field(bool& target, const std::string& where, const char* key) {
  return [&target, where, key](const json& v) {
    if (!v.is_boolean()) {
      fail(where, std::string("\"") + key + "\" must be true or false, got " + describe_json(v));
    }
    target = v.get<bool>();
  };
}

std::string base_dir(const std::string& source) {
  const std::filesystem::path p(source);
  return p.has_parent_path() ? p.parent_path().string() : std::string();
}

// A relative path in a config file is relative to the file's folder.
std::string resolve(const std::string& path, const std::string& dir) {
  if (dir.empty() || std::filesystem::path(path).is_absolute()) return path;
  const auto joined = std::filesystem::path(dir) / path;
  return std::filesystem::exists(joined) ? joined.string() : path;
}

// "random" (no pairs), {"mismatch": prior} (the pairs the prior ranks the wrong way relative to
// the truth) or [[cause id, cause id], ...].
std::vector<CausePair> doorway_pairs_from_json(const json& v, const EnvConfig& config,
                                               const std::string& source,
                                               const std::string& dir) {
  const semantics::Tables& truth = config.truth;
  const std::string w = source + ": rooms.doorway_causes";
  const char* expected =
      "expected \"random\", {\"mismatch\": prior graph or preset, \"rank_by\": \"dwell\" | \"step\"} "
      "or [[cause id, cause id], ...]";
  if (v.is_string()) {
    if (v.get<std::string>() != "random") fail(w, "'" + v.get<std::string>() + "', " + expected);
    return {};
  }
  std::vector<CausePair> pairs;
  if (v.is_object()) {
    CrossingCost rank_by = CrossingCost::kExpectedDwell;
    for (auto it = v.begin(); it != v.end(); ++it) {
      if (it.key() == "rank_by") {
        if (!it.value().is_string()) fail(w, "\"rank_by\" must be \"dwell\" or \"step\"");
        try {
          rank_by = parse_crossing_cost(it.value().get<std::string>());
        } catch (const std::invalid_argument& e) {
          fail(w, std::string("rank_by: ") + e.what());
        }
      } else if (it.key() != "mismatch") {
        fail(w, "unknown key '" + it.key() + "' (expected mismatch, rank_by)");
      }
    }
    if (!v.contains("mismatch") || !v["mismatch"].is_string()) {
      fail(w, std::string("got ") + describe_json(v) + ", " + expected);
    }
    const std::string name = v["mismatch"].get<std::string>();
    semantics::Tables prior;
    try {
      const bool is_preset = static_cast<bool>(semantics::preset_json(name));
      prior = semantics::tables_from_graph(
          semantics::load_graph_or_preset(is_preset ? name : resolve(name, dir)));
    } catch (const semantics::GraphError& e) {
      fail(w, std::string("mismatch: ") + e.what());
    }
    try {
      pairs = mismatched_cause_pairs(crossing_prices(config, config.truth, rank_by),
                                     crossing_prices(config, prior, rank_by));
    } catch (const std::invalid_argument& e) {
      fail(w, std::string("mismatch against '") + name + "': " + e.what());
    }
    if (pairs.empty()) {
      fail(w, "mismatch against '" + name +
                  "': the prior ranks no two causes the wrong way relative to the truth");
    }
    return pairs;
  }
  if (!v.is_array() || v.empty()) fail(w, std::string("got ") + describe_json(v) + ", " + expected);
  for (std::size_t i = 0; i < v.size(); ++i) {
    const std::string at = w + "[" + std::to_string(i) + "]";
    if (!v[i].is_array() || v[i].size() != 2 || !v[i][0].is_string() || !v[i][1].is_string()) {
      fail(at, "expected a pair of cause ids [\"a\", \"b\"], got " + describe_json(v[i]));
    }
    CausePair p{};
    for (int k = 0; k < 2; ++k) {
      const std::string id = v[i][k].get<std::string>();
      const auto index = truth.schema.cause_index(id);
      if (!index) fail(at, "'" + id + "' is not a cause of the truth tables");
      p[static_cast<std::size_t>(k)] = *index;
    }
    pairs.push_back(p);
  }
  return pairs;
}

}  // namespace

EnvConfig env_config_from_json(const std::string& text, const std::string& source) {
  json j;
  try {
    j = semantics::parse_json_strict(text, source);
  } catch (const semantics::JsonInputError& e) {
    throw std::invalid_argument(e.what());
  }
  EnvConfig c;
  const std::string dir = base_dir(source);
  json effect_kinds_json, doorway_causes_json;
  const std::string& s = source;
  std::map<std::string, std::function<void(const json&)>> fields{
      {"width", int_field(c.width, s, "width")},
      {"height", int_field(c.height, s, "height")},
      {"num_agents", int_field(c.num_agents, s, "num_agents")},
      {"r_obs", int_field(c.r_obs, s, "r_obs")},
      {"r_com", int_field(c.r_com, s, "r_com")},
      {"frontier_features", bool_field(c.frontier_features, s, "frontier_features")},
      {"t_max", int_field(c.t_max, s, "t_max")},
      {"coverage_threshold", real_field(c.coverage_threshold, s, "coverage_threshold")},
      {"terminate_on_coverage", bool_field(c.terminate_on_coverage, s, "terminate_on_coverage")},
      {"density",
       [&](const json& v) {
         if (v.is_string()) {
           try {
             c.density = parse_density(v.get<std::string>());
           } catch (const std::invalid_argument& e) {
             fail(s, e.what());
           }
         } else {
           real_field(c.density, s, "density")(v);
         }
       }},
      {"map_seed_base", u64_field(c.map_seed_base, s, "map_seed_base")},
      {"num_maps", int_field(c.num_maps, s, "num_maps")},
      {"cluster_min", int_field(c.cluster_min, s, "cluster_min")},
      {"cluster_max", int_field(c.cluster_max, s, "cluster_max")},
      {"maps",
       [&](const json& v) {
         if (v.is_string()) {
           c.maps = std::make_shared<const MapSet>(load_map_set(resolve(v.get<std::string>(), dir)));
         } else if (v.is_array()) {
           MapSet set;
           set.name = s;
           for (std::size_t i = 0; i < v.size(); ++i) {
             set.maps.push_back(map_from_json(v[i], s + ": maps[" + std::to_string(i) + "]"));
           }
           c.maps = std::make_shared<const MapSet>(std::move(set));
         } else {
           fail(s, "\"maps\" must be a map-set file path or an array of maps");
         }
       }},
      {"layout",
       [&](const json& v) {
         if (!v.is_string()) fail(s, "\"layout\" must be \"regions\" or \"rooms\", got " + describe_json(v));
         try {
           c.layout = parse_map_layout(v.get<std::string>());
         } catch (const std::invalid_argument& e) {
           fail(s, std::string("\"layout\": ") + e.what());
         }
       }},
      {"rooms",
       [&](const json& v) {
         auto& r = c.rooms;
         const std::string w = s + ": rooms";
         read_object(v, w,
                     {{"columns", int_field(r.columns, w, "columns")},
                      {"rows", int_field(r.rows, w, "rows")},
                      {"band", int_field(r.band, w, "band")},
                      {"doorways", int_field(r.doorways, w, "doorways")},
                      {"doorway_causes", [&](const json& d) { doorway_causes_json = d; }}});
       }},
      {"randomize_starts", bool_field(c.randomize_starts, s, "randomize_starts")},
      {"truth",
       [&](const json& v) {
         try {
           if (v.is_string()) {
             const std::string name = v.get<std::string>();
             const bool is_preset = static_cast<bool>(semantics::preset_json(name));
             c.truth = semantics::tables_from_graph(
                 semantics::load_graph_or_preset(is_preset ? name : resolve(name, dir)));
           } else if (v.is_object()) {
             c.truth = semantics::tables_from_graph(semantics::graph_from_json(v, s + ": truth"));
           } else {
             fail(s, "\"truth\" must be a preset name, a graph file or a graph object");
           }
         } catch (const semantics::GraphError& e) {
           fail(s, std::string("\"truth\": ") + e.what());
         }
       }},
      {"event_probability", real_field(c.event_probability, s, "event_probability")},
      {"effects",
       [&](const json& v) {
         const std::string w = s + ": effects";
         read_object(v, w,
                     {{"delay_steps", int_field(c.effects.delay_steps, w, "delay_steps")},
                      {"coverage_loss_steps",
                       int_field(c.effects.coverage_loss_steps, w, "coverage_loss_steps")},
                      {"damage_failure_probability",
                       real_field(c.effects.damage_failure_probability, w,
                                  "damage_failure_probability")},
                      {"abort_removes_agent",
                       bool_field(c.effects.abort_removes_agent, w, "abort_removes_agent")}});
       }},
      {"effect_kinds", [&](const json& v) { effect_kinds_json = v; }},
      {"diagnostic",
       [&](const json& v) {
         auto& d = c.diagnostic;
         const std::string w = s + ": diagnostic";
         read_object(v, w,
                     {{"mode_accuracy", real_field(d.mode_accuracy, w, "mode_accuracy")},
                      {"effect_accuracy", real_field(d.effect_accuracy, w, "effect_accuracy")},
                      {"correct_confidence_low",
                       real_field(d.correct_confidence_low, w, "correct_confidence_low")},
                      {"wrong_confidence_high",
                       real_field(d.wrong_confidence_high, w, "wrong_confidence_high")},
                      {"mode_observed", real_field(d.mode_observed, w, "mode_observed")},
                      {"effect_observed", real_field(d.effect_observed, w, "effect_observed")}});
       }},
      {"observation_noise", real_field(c.observation_noise, s, "observation_noise")},
      {"actuation_noise", real_field(c.actuation_noise, s, "actuation_noise")},
      {"normalize_reward", bool_field(c.normalize_reward, s, "normalize_reward")},
  };
  read_object(j, s, fields);

  // effect_kinds refer to the effect ids of the (possibly replaced) truth tables.
  if (!effect_kinds_json.is_null()) {
    if (!effect_kinds_json.is_object()) {
      fail(s, "\"effect_kinds\" must be an object {effect id: kind}");
    }
    c.effect_kinds = c.resolved_effect_kinds();
    for (auto it = effect_kinds_json.begin(); it != effect_kinds_json.end(); ++it) {
      const auto e = c.truth.schema.effect_index(it.key());
      if (!e) fail(s, "\"effect_kinds\": '" + it.key() + "' is not an effect of the truth tables");
      if (!it.value().is_string()) fail(s, "\"effect_kinds\": kind of '" + it.key() + "' must be a string");
      try {
        c.effect_kinds[static_cast<std::size_t>(*e)] = parse_effect_kind(it.value().get<std::string>());
      } catch (const std::invalid_argument& ex) {
        fail(s, std::string("\"effect_kinds\": ") + ex.what());
      }
    }
  }
  // doorway_causes name causes of the (possibly replaced) truth tables.
  if (!doorway_causes_json.is_null()) {
    c.rooms.doorway_pairs = doorway_pairs_from_json(doorway_causes_json, c, s, dir);
  }
  std::string error;
  if (!c.is_valid(&error)) fail(s, error);
  return c;
}

EnvConfig load_env_config(const std::string& path) {
  std::string text;
  try {
    text = semantics::read_input_file(path, kMaxConfigFileBytes);
  } catch (const semantics::JsonInputError& e) {
    throw std::invalid_argument(e.what());
  }
  return env_config_from_json(text, path);
}

std::string env_config_to_json(const EnvConfig& c) {
  json j;
  j["width"] = c.width;
  j["height"] = c.height;
  j["num_agents"] = c.num_agents;
  j["r_obs"] = c.r_obs;
  j["r_com"] = c.r_com;
  // Only when on, like the layout keys: VecEnv::load_state compares this text, and states saved
  // before the setting existed must still load.
  if (c.frontier_features) j["frontier_features"] = true;
  j["t_max"] = c.t_max;
  j["coverage_threshold"] = c.coverage_threshold;
  j["terminate_on_coverage"] = c.terminate_on_coverage;
  const std::string dn = density_name(c.density);
  if (dn == "low" || dn == "medium" || dn == "high") {
    j["density"] = dn;
  } else {
    j["density"] = c.density;
  }
  j["map_seed_base"] = c.map_seed_base;
  j["num_maps"] = c.num_maps;
  j["cluster_min"] = c.cluster_min;
  j["cluster_max"] = c.cluster_max;
  if (c.maps) {
    json maps = json::array();
    for (const Map& m : c.maps->maps) maps.push_back(map_to_json(m, &c.truth.schema));
    j["maps"] = maps;
  }
  // The layout and its rooms settings only for rooms: a regions config (all configs before the
  // layouts existed) writes what it always did, so saved world states and checkpoints of then
  // still match it (VecEnv::load_state compares this text).
  if (c.layout == MapLayout::kRooms) {
    j["layout"] = std::string(to_string(c.layout));
    json pairs = "random";
    if (!c.rooms.doorway_pairs.empty()) {
      pairs = json::array();
      for (const CausePair& p : c.rooms.doorway_pairs) {
        const auto& ids = c.truth.schema.cause_ids;
        const auto id = [&ids](int k) {
          return k >= 0 && k < static_cast<int>(ids.size()) ? ids[static_cast<std::size_t>(k)]
                                                            : std::to_string(k);
        };
        pairs.push_back(json::array({id(p[0]), id(p[1])}));
      }
    }
    j["rooms"] = {{"columns", c.rooms.columns},
                  {"rows", c.rooms.rows},
                  {"band", c.rooms.band},
                  {"doorways", c.rooms.doorways},
                  {"doorway_causes", pairs}};
  }
  j["randomize_starts"] = c.randomize_starts;
  const semantics::Tables& paper = paper_true_tables();
  const bool is_paper = c.truth.schema == paper.schema && c.truth.w_cm == paper.w_cm &&
                        c.truth.w_me == paper.w_me && c.truth.severity == paper.severity &&
                        c.truth.cm_support == paper.cm_support &&
                        c.truth.me_support == paper.me_support;
  if (is_paper) {
    j["truth"] = "paper-true";
  } else {
    j["truth"] = semantics::graph_to_json(semantics::graph_from_tables(c.truth));
  }
  j["event_probability"] = c.event_probability;
  j["effects"] = {{"delay_steps", c.effects.delay_steps},
                  {"coverage_loss_steps", c.effects.coverage_loss_steps},
                  {"damage_failure_probability", c.effects.damage_failure_probability},
                  {"abort_removes_agent", c.effects.abort_removes_agent}};
  if (!c.effect_kinds.empty()) {
    json kinds = json::object();
    for (std::size_t e = 0; e < c.effect_kinds.size() && e < c.truth.schema.effect_ids.size(); ++e) {
      kinds[c.truth.schema.effect_ids[e]] = std::string(to_string(c.effect_kinds[e]));
    }
    j["effect_kinds"] = kinds;
  }
  const auto& d = c.diagnostic;
  j["diagnostic"] = {{"mode_accuracy", d.mode_accuracy},
                     {"effect_accuracy", d.effect_accuracy},
                     {"correct_confidence_low", d.correct_confidence_low},
                     {"wrong_confidence_high", d.wrong_confidence_high},
                     {"mode_observed", d.mode_observed},
                     {"effect_observed", d.effect_observed}};
  j["observation_noise"] = c.observation_noise;
  j["actuation_noise"] = c.actuation_noise;
  j["normalize_reward"] = c.normalize_reward;
  return j.dump(2) + "\n";
}

}  // namespace fmea::env
