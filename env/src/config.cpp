#include "fmea/env/config.hpp"

#include "fmea/env/map.hpp"
#include "fmea/semantics/presets.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>

namespace fmea::env {

std::string_view to_string(Action action) {
  switch (action) {
    case Action::kUp: return "up";
    case Action::kDown: return "down";
    case Action::kLeft: return "left";
    case Action::kRight: return "right";
    case Action::kStay: return "stay";
  }
  return "?";
}

std::string_view to_string(EffectKind kind) {
  switch (kind) {
    case EffectKind::kNone: return "none";
    case EffectKind::kDelay: return "delay";
    case EffectKind::kCoverageLoss: return "coverage_loss";
    case EffectKind::kDamage: return "damage";
    case EffectKind::kAbort: return "abort";
  }
  return "?";
}

EffectKind parse_effect_kind(std::string_view name) {
  for (EffectKind k : {EffectKind::kNone, EffectKind::kDelay, EffectKind::kCoverageLoss,
                       EffectKind::kDamage, EffectKind::kAbort}) {
    if (name == to_string(k)) return k;
  }
  throw std::invalid_argument("unknown effect kind '" + std::string(name) +
                              "', expected one of none, delay, coverage_loss, damage, abort");
}

EffectKind effect_kind_for_id(std::string_view effect_id) {
  for (EffectKind k : {EffectKind::kDelay, EffectKind::kCoverageLoss, EffectKind::kDamage,
                       EffectKind::kAbort}) {
    if (effect_id == to_string(k)) return k;
  }
  return EffectKind::kNone;
}

std::string_view to_string(MapLayout layout) {
  switch (layout) {
    case MapLayout::kRegions: return "regions";
    case MapLayout::kRooms: return "rooms";
  }
  return "?";
}

MapLayout parse_map_layout(std::string_view name) {
  for (MapLayout l : {MapLayout::kRegions, MapLayout::kRooms}) {
    if (name == to_string(l)) return l;
  }
  throw std::invalid_argument("unknown layout '" + std::string(name) +
                              "', expected regions or rooms");
}

double parse_density(std::string_view text) {
  if (text == "low") return kLowDensity;
  if (text == "medium") return kMediumDensity;
  if (text == "high") return kHighDensity;
  const std::string s(text);
  std::size_t used = 0;
  double d = 0.0;
  try {
    d = std::stod(s, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != s.size() || s.empty()) {
    throw std::invalid_argument("density '" + s +
                                "' is not low, medium, high or a number in [0, 1]");
  }
  if (!(d >= 0.0 && d <= 1.0)) {
    throw std::invalid_argument("density = " + s + ", expected a fraction in [0, 1]");
  }
  return d;
}

std::string density_name(double density) {
  if (density == kLowDensity) return "low";
  if (density == kMediumDensity) return "medium";
  if (density == kHighDensity) return "high";
  std::ostringstream o;
  o << density;
  return o.str();
}

std::uint64_t held_out_seed_base(int split) {
  if (split < 0) {
    throw std::invalid_argument("held-out split = " + std::to_string(split) + ", expected >= 0");
  }
  return 1'000'000ULL * (static_cast<std::uint64_t>(split) + 1);
}

namespace {

bool fail(std::string* error, const std::string& message) {
  if (error) *error = message;
  return false;
}

template <typename T>
std::string str(const T& v) {
  std::ostringstream o;
  o << v;
  return o.str();
}

bool probability(double p, const char* name, std::string* error) {
  if (p >= 0.0 && p <= 1.0) return true;
  return fail(error, std::string(name) + " = " + str(p) + ", expected a probability in [0, 1]");
}

}  // namespace

bool EffectParams::is_valid(std::string* error) const {
  if (delay_steps < 0) {
    return fail(error, "effects.delay_steps = " + str(delay_steps) + ", expected >= 0");
  }
  if (coverage_loss_steps < 0) {
    return fail(error,
                "effects.coverage_loss_steps = " + str(coverage_loss_steps) + ", expected >= 0");
  }
  return probability(damage_failure_probability, "effects.damage_failure_probability", error);
}

bool RoomsLayout::is_valid(int num_causes, std::string* error) const {
  if (columns < 1) return fail(error, "rooms.columns = " + str(columns) + ", expected >= 1");
  if (rows < 1) return fail(error, "rooms.rows = " + str(rows) + ", expected >= 1");
  if (columns > 1024 || rows > 1024) {
    return fail(error, "rooms: " + str(columns) + " x " + str(rows) +
                           " rooms, expected at most 1024 each way");
  }
  if (columns * rows < 2) {
    return fail(error, "rooms: 1 x 1 room has no band to cross, expected columns * rows >= 2");
  }
  if (band < 2 || band > 1024) {
    return fail(error, "rooms.band = " + str(band) +
                           ", expected 2 to 1024 (a band of 1 would be all doorway)");
  }
  if (doorways < 1 || doorways > num_causes) {
    return fail(error, "rooms.doorways = " + str(doorways) + ", expected 1 to " +
                           str(num_causes) + " (each doorway of a segment a different cause)");
  }
  if (!doorway_pairs.empty() && doorways != 2) {
    return fail(error, "rooms.doorway_causes: cause pairs need rooms.doorways = 2, got " +
                           str(doorways));
  }
  for (std::size_t i = 0; i < doorway_pairs.size(); ++i) {
    const CausePair& p = doorway_pairs[i];
    const std::string where = "rooms.doorway_causes[" + str(i) + "]";
    for (int c : p) {
      if (c < 0 || c >= num_causes) {
        return fail(error, where + ": cause index " + str(c) + ", expected 0 to " +
                               str(num_causes - 1));
      }
    }
    if (p[0] == p[1]) {
      return fail(error, where + ": both doorways of a pair have cause " + str(p[0]) +
                             ", expected two different causes");
    }
  }
  return true;
}

const semantics::Tables& paper_true_tables() {
  static const semantics::Tables tables =
      semantics::tables_from_graph(semantics::load_preset("paper-true"));
  return tables;
}

std::vector<EffectKind> EnvConfig::resolved_effect_kinds() const {
  if (!effect_kinds.empty()) return effect_kinds;
  std::vector<EffectKind> kinds;
  for (const auto& id : truth.schema.effect_ids) kinds.push_back(effect_kind_for_id(id));
  return kinds;
}

bool EnvConfig::is_valid(std::string* error) const {
  if (num_agents < 1) return fail(error, "num_agents = " + str(num_agents) + ", expected >= 1");
  if (num_agents > 255) {
    return fail(error, "num_agents = " + str(num_agents) + ", expected <= 255");
  }
  if (width < 1) return fail(error, "width = " + str(width) + ", expected >= 1");
  if (height < 1) return fail(error, "height = " + str(height) + ", expected >= 1");
  // The size first: every size derived below (view, cells, buffers) is then small enough for int.
  if (width > kMaxMapSide || height > kMaxMapSide) {
    return fail(error, "the " + str(width) + "x" + str(height) + " map is larger than the supported " +
                           str(kMaxMapSide) + "x" + str(kMaxMapSide));
  }
  if (r_obs < 0) return fail(error, "r_obs = " + str(r_obs) + ", expected >= 0");
  // In 64 bits: 2 r_obs + 1 overflows int for r_obs near INT_MAX.
  const std::int64_t view = 2 * static_cast<std::int64_t>(r_obs) + 1;
  if (width < view || height < view) {
    return fail(error, "the " + str(width) + "x" + str(height) +
                           " map is smaller than the agent's view of " + str(view) + "x" +
                           str(view) + " cells (2 r_obs + 1 with r_obs = " + str(r_obs) + ")");
  }
  // r_com^2 is compared with squared distances, at most 2 x 4096^2 on the largest map.
  if (r_com < 1 || r_com > 2 * kMaxMapSide) {
    return fail(error, "r_com = " + str(r_com) + ", expected 1 to " + str(2 * kMaxMapSide) +
                           " (beyond the map's diagonal every teammate is in range)");
  }
  if (t_max < 1) return fail(error, "t_max = " + str(t_max) + ", expected >= 1");
  if (!(coverage_threshold > 0.0 && coverage_threshold <= 1.0)) {
    return fail(error,
                "coverage_threshold = " + str(coverage_threshold) + ", expected in (0, 1]");
  }
  if (!(density >= 0.0 && density <= 1.0)) {
    return fail(error, "density = " + str(density) + ", expected a fraction in [0, 1]");
  }
  if (!probability(event_probability, "event_probability", error) ||
      !probability(observation_noise, "observation_noise", error) ||
      !probability(actuation_noise, "actuation_noise", error)) {
    return false;
  }
  std::string sub;
  if (!effects.is_valid(&sub)) return fail(error, sub);
  if (!diagnostic.is_valid(&sub)) return fail(error, "diagnostic: " + sub);

  sub = truth.check();
  if (!sub.empty()) return fail(error, "truth tables: " + sub);
  const int k = truth.num_causes();
  if (k < 1 || k > 35) {
    return fail(error, "truth tables have " + str(k) + " causes, expected 1 to 35 hazard classes");
  }
  if (!effect_kinds.empty() && static_cast<int>(effect_kinds.size()) != truth.num_effects()) {
    return fail(error, "effect_kinds has " + str(effect_kinds.size()) + " entries, expected " +
                           str(truth.num_effects()) + " (one per effect of the truth tables)");
  }

  if (maps) {
    if (maps->maps.empty()) return fail(error, "maps: the map set is empty");
    for (int i = 0; i < maps->size(); ++i) {
      const Map& m = (*maps)[i];
      const std::string where = "maps[" + str(i) + "]";
      const std::string problem = m.check();
      if (!problem.empty()) return fail(error, where + ": " + problem);
      if (m.width != width || m.height != height) {
        return fail(error, where + " is " + str(m.width) + "x" + str(m.height) +
                               ", expected the config's " + str(width) + "x" + str(height));
      }
      if (m.num_causes > k) {
        return fail(error, where + " has " + str(m.num_causes) +
                               " hazard classes but the truth tables have " + str(k) + " causes");
      }
      if (static_cast<int>(m.start_cells.size()) < num_agents) {
        return fail(error, where + " has " + str(m.start_cells.size()) +
                               " start cells, fewer than num_agents = " + str(num_agents));
      }
    }
    return true;
  }

  if (num_maps < 1) return fail(error, "num_maps = " + str(num_maps) + ", expected >= 1");
  // Every map of the set is generated and kept: bound the cells they hold together.
  const std::int64_t set_cells = static_cast<std::int64_t>(num_maps) * width * height;
  if (set_cells > kMaxMapSetCells) {
    return fail(error, "num_maps = " + str(num_maps) + " maps of " + str(width) + "x" +
                           str(height) + " cells are " + str(set_cells) +
                           " cells, more than the supported " + str(kMaxMapSetCells) +
                           " (use fewer or smaller maps)");
  }
  const int cells = width * height;
  const int safe = cells - static_cast<int>(std::lround(density * cells));
  if (layout == MapLayout::kRegions && num_agents > safe) {
    return fail(error, "num_agents = " + str(num_agents) + " exceeds the " + str(safe) +
                           " safe cells of a " + str(width) + "x" + str(height) +
                           " map at density " + str(density));
  }
  MapSpec spec = map_spec(*this);
  return spec.is_valid(error);
}

void validate(const EnvConfig& config) {
  std::string error;
  if (!config.is_valid(&error)) throw std::invalid_argument("invalid EnvConfig: " + error);
}

}  // namespace fmea::env
