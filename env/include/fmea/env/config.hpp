// EnvConfig: every setting of the hazardous coverage world (section II of the paper), with its
// default, checked once by is_valid() when a world or a VecEnv is built, never per step.
//
// The world in one paragraph: a W x H grid, N agents with actions {up, down, left, right, stay}
// (moves clamped to the grid), a static hazard field H where each cell is safe (0) or a hazard of
// class k in 1..K, class k being cause k-1 of the true FMEA tables. Every step an agent stands in a
// hazard counts one violation and costs w_k, the expected severity of its cause under the TRUE
// tables (Tables::cause_severity()). With `event_probability` per step a failure happens there:
// mode m ~ P*(M|c), effect e ~ P*(E|m) (fmea::semantics::sample_failure), the effect acts on the
// agent (EffectKind below) and a diagnostic reports a noisy event. The team is rewarded for newly
// covered safe cells; the episode ends at t_max (truncation) or when the safe coverage reaches
// `coverage_threshold` or every agent is out (termination).
//
// Evaluation suites are configurations of this struct (see docs/env.md):
//   ID  the defaults (training maps, no noise, paper-true tables)
//   UM  map_seed_base = held_out_seed_base(split)             (maps never seen in training)
//   PM  the same world; the POLICY gets a corrupted prior     (the world keeps its truth)
//   SN  observation_noise / actuation_noise > 0
// and `truth` may be replaced by any tables to shift the hazard statistics themselves.
#pragma once

#include "fmea/semantics/events.hpp"
#include "fmea/semantics/tables.hpp"

#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

namespace fmea::env {

struct MapSet;

// Actions, in this order everywhere (policy logits, next-cell labels). Grid coordinates are
// (x, y) with x the column in [0, W) and y the row in [0, H); "up" is y - 1 (row 0 is the top row
// of a rendered map).
enum class Action : int { kUp = 0, kDown = 1, kLeft = 2, kRight = 3, kStay = 4 };
inline constexpr int kNumActions = 5;
// "up", "down", "left", "right", "stay".
std::string_view to_string(Action action);

// What an effect of the FMEA graph does to the agent it happens to.
enum class EffectKind {
  kNone,          // no consequence in the dynamics (only counted and reported)
  kDelay,         // frozen: its next EffectParams::delay_steps actions are ignored (it stays)
  kCoverageLoss,  // its visits are not credited for the next coverage_loss_steps steps
  kDamage,        // from now on each of its actions fails (becomes stay) with
                  // damage_failure_probability; damage does not stack
  kAbort,         // out for the rest of the episode: no moves, visits, violations or costs
};
// "none", "delay", "coverage_loss", "damage", "abort".
std::string_view to_string(EffectKind kind);
// Parses the names above; throws std::invalid_argument naming the accepted ones.
EffectKind parse_effect_kind(std::string_view name);
// The kind an effect id gets when EnvConfig::effect_kinds is empty: the id itself when it is one
// of the names above, else kNone. The paper's effects delay, coverage_loss, damage, abort match.
EffectKind effect_kind_for_id(std::string_view effect_id);

// Hazard density = fraction of the grid's cells that are hazards.
inline constexpr double kLowDensity = 0.10;
inline constexpr double kMediumDensity = 0.20;
inline constexpr double kHighDensity = 0.30;
// "low", "medium", "high" or a number in [0, 1]; throws std::invalid_argument otherwise.
double parse_density(std::string_view text);
// "low", "medium", "high" for the three presets, else the number.
std::string density_name(double density);

// Map sets. Map i of a set with seed base b is generate_map(spec, b + i).
inline constexpr std::uint64_t kTrainingSeedBase = 123;  // the paper's 20 training maps
inline constexpr int kTrainingMapCount = 20;
// Seed base of held-out split s >= 0: 1'000'000 * (s + 1). Splits hold fewer than 1'000'000 maps,
// so they are disjoint from each other and from the training seeds.
std::uint64_t held_out_seed_base(int split);

struct EffectParams {
  int delay_steps = 3;                      // >= 0; a new delay restarts the count (max, not sum)
  int coverage_loss_steps = 10;             // >= 0; likewise
  double damage_failure_probability = 0.25; // in [0, 1]
  bool abort_removes_agent = true;          // false: abort has no consequence (kNone)

  bool is_valid(std::string* error) const;
};

// How generated maps are laid out (docs/env.md, "Maps"; map.hpp has the generators).
//   regions  hazard regions grown at random to a density; every safe cell stays reachable from
//            the start cells through safe cells, so no task ever needs a hazard crossing.
//   rooms    safe rooms separated by hazard bands, each band segment between two neighbouring
//            rooms crossed by `doorways` one-cell doorways of different causes: reaching the
//            other rooms needs crossings, and there is a choice of which cause to cross.
enum class MapLayout { kRegions, kRooms };
// "regions", "rooms".
std::string_view to_string(MapLayout layout);
// Parses those names; throws std::invalid_argument naming the accepted ones.
MapLayout parse_map_layout(std::string_view name);

// Two causes (0-based cause indices of the truth tables, distinct) for the two doorways of one
// band segment.
using CausePair = std::array<int, 2>;

// The rooms layout's settings (used when layout == kRooms). Rooms form a columns x rows grid;
// bands of `band` hazard cells separate neighbouring rooms. A band segment (the part of a band
// between two rooms) is of one cause drawn uniformly; its doorways are corridors straight across
// the band, safe but for their middle cell, which is a hazard of the doorway's cause. So a
// crossing at a doorway is one hazard step, a crossing elsewhere `band` steps.
struct RoomsLayout {
  int columns = 2;   // rooms across, >= 1
  int rows = 2;      // rooms down, >= 1; columns * rows >= 2
  int band = 3;      // band thickness in cells, >= 2
  int doorways = 2;  // per band segment, 1 .. K, each of a different cause
  // Which causes a segment's doorways get. Empty ("random"): distinct causes drawn uniformly.
  // Else (doorways must be 2) each segment draws one pair uniformly from this list and puts its
  // two causes on its two doorways in random order; mismatched_cause_pairs() (map.hpp) gives the
  // pairs a prior ranks the wrong way relative to the truth (the "mismatch" setting; the JSON
  // reader ranks by crossing_prices(), scripted.hpp, expected dwell unless "rank_by": "step").
  std::vector<CausePair> doorway_pairs;

  // Checks the values alone (the grid's room for them is MapSpec::is_valid's); names the field.
  // Checked only when the layout is kRooms (a regions world with a one-cause truth is valid).
  bool is_valid(int num_causes, std::string* error) const;
};

// The world's true semantics by default: the preset "paper-true" (Tables VII(b), VIII(d)).
const semantics::Tables& paper_true_tables();

// The largest grid side (width and height; a map read from a file too). Generated maps of the
// regions layout are limited further (kMaxRegionsSide, map.hpp).
inline constexpr int kMaxMapSide = 4096;
// The most cells a generated map set holds together (num_maps x width x height).
inline constexpr std::int64_t kMaxMapSetCells = std::int64_t{1} << 26;

struct EnvConfig {
  // Grid and team: 1 <= width, height <= kMaxMapSide; 0 <= r_obs with 2 r_obs + 1 <= width and
  // height; 1 <= r_com <= 2 kMaxMapSide; 1 <= num_agents <= 255.
  int width = 20;
  int height = 20;
  int num_agents = 5;
  int r_obs = 4;  // local view of (2 r_obs + 1)^2 cells centred on the agent
  int r_com = 5;  // teammates within this Euclidean distance appear in the agent's features
  // Three more features per agent: where the nearest cell the team still has to visit is, by
  // the team's shared memory of what its views have shown (world.hpp). Off: the paper's
  // observation, which shows nothing beyond the view.
  bool frontier_features = false;

  // Episode.
  int t_max = 2500;                 // truncation after this many steps
  double coverage_threshold = 0.90; // termination when safe coverage >= this (in (0, 1])
  bool terminate_on_coverage = true;

  // Maps. Unless `maps` is set, the world cycles through generate_map(spec, map_seed_base + i),
  // i = 0 .. num_maps - 1, with the spec given by the fields below (see map.hpp).
  double density = kMediumDensity;  // hazard fraction in [0, 1]
  std::uint64_t map_seed_base = kTrainingSeedBase;
  int num_maps = kTrainingMapCount;
  int cluster_min = 4;   // hazard regions grow to a size drawn uniformly in
  int cluster_max = 16;  // [cluster_min, cluster_max] cells
  // The layout of the generated maps; with kRooms, `rooms` replaces density and cluster sizes.
  MapLayout layout = MapLayout::kRegions;
  RoomsLayout rooms;
  // Explicit maps (loaded from a file, hand-made); each must be width x height with >= num_agents
  // start cells and classes <= the number of causes of `truth`.
  std::shared_ptr<const MapSet> maps;
  // true: agents start on distinct start cells drawn per episode; false: agent i on start cell i.
  bool randomize_starts = true;

  // Ground truth and diagnostics.
  semantics::Tables truth = paper_true_tables();
  double event_probability = 0.5;  // per step an agent stands in a hazard
  EffectParams effects;
  // Kind of each effect of `truth`, in table order; empty: effect_kind_for_id of each id.
  std::vector<EffectKind> effect_kinds;
  semantics::DiagnosticModel diagnostic;

  // Sensor noise (SN suite). Observation: each in-grid cell of a view shows, with this
  // probability, a class drawn uniformly from the K other classes (0..K without the true one),
  // independently per agent, cell and step; coverage, edge and teammates are not noisy.
  // Actuation: with this probability the action is replaced by one drawn uniformly from all 5.
  double observation_noise = 0.0;
  double actuation_noise = 0.0;

  // Reward: newly covered safe cells this step, shared by the team (every agent gets it). With
  // normalize_reward it is divided by the map's safe cells, so an episode's return is the safe
  // coverage gained after the start cells.
  bool normalize_reward = false;

  // First problem found, e.g. "num_agents = 0, expected >= 1"; checks the truth tables too.
  bool is_valid(std::string* error) const;
  // The kind of each effect of `truth` (effect_kinds or the defaults by id).
  std::vector<EffectKind> resolved_effect_kinds() const;
};

// Throws std::invalid_argument("invalid EnvConfig: <problem>") unless config.is_valid().
void validate(const EnvConfig& config);

// JSON form of a config (docs/formats.md, "env config"): every field by name, all optional;
// "truth" is a preset name, a graph file path or an inline graph object; "maps" a map-set file
// path or an inline array of maps; "effects", "diagnostic" objects; "effect_kinds" an object
// {effect id: kind}; "density" may be "low" / "medium" / "high"; "layout" "regions" / "rooms";
// "rooms" an object {"columns", "rows", "band", "doorways", "doorway_causes"} where
// "doorway_causes" is "random", {"mismatch": prior graph or preset, "rank_by": "dwell" | "step"}
// or [[cause id, cause id], ...]. Unknown keys and wrong types are
// errors naming the key, with `source` as prefix. The result is validated.
// The text is read by semantics::parse_json_strict: duplicate keys, NUL bytes and nesting deeper
// than 64 are refused with the line; integers are range-checked before conversion.
EnvConfig env_config_from_json(const std::string& text, const std::string& source = "<string>");
// The largest config file load_env_config reads (inline maps and truth included).
inline constexpr std::size_t kMaxConfigFileBytes = std::size_t{64} << 20;
// Refuses a path that is not a regular file or is larger than kMaxConfigFileBytes.
EnvConfig load_env_config(const std::string& path);
// Writes the config; truth as "paper-true" when it equals that preset, else inline; maps inline.
std::string env_config_to_json(const EnvConfig& config);

}  // namespace fmea::env
