#include "fmea/env/map.hpp"

#include "fmea/env/metrics.hpp"
#include "random.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <tuple>

namespace fmea::env {

namespace {

constexpr std::string_view kClassChars = ".123456789ABCDEFGHIJKLMNOPQRSTUVWXYZ";

int ceil_sqrt(int n) {
  int s = static_cast<int>(std::sqrt(static_cast<double>(n)));
  while (s * s < n) ++s;
  while (s > 0 && (s - 1) * (s - 1) >= n) --s;
  return s;
}

int start_side(const MapSpec& spec) {
  return std::max(ceil_sqrt(spec.num_start_cells), std::min({3, spec.width, spec.height}));
}

// A room holds the start region, and its `doorways` doorways one cell apart on each side.
int min_room_side(const MapSpec& spec) {
  return std::max(start_side(spec), 2 * spec.rooms.doorways - 1);
}

// A random permutation's first `count` entries of 0 .. n - 1 (partial Fisher-Yates).
std::vector<int> draw_distinct(int n, int count, std::mt19937_64& rng) {
  std::vector<int> v(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) v[i] = i;
  for (int i = 0; i < count; ++i) std::swap(v[i], v[i + internal::uniform_int(rng, n - i)]);
  v.resize(static_cast<std::size_t>(count));
  return v;
}

// Room sizes along one axis: an even split of what the bands leave, the remainder to rooms drawn
// at random, then each band shifted by -1, 0 or +1 where both its rooms keep `min_size`.
std::vector<int> split_axis(int length, int count, int band, int min_size, std::mt19937_64& rng) {
  const int left = length - (count - 1) * band;
  std::vector<int> sizes(static_cast<std::size_t>(count), left / count);
  for (int i : draw_distinct(count, left % count, rng)) ++sizes[i];
  for (int i = 0; i + 1 < count; ++i) {
    const int shift = internal::uniform_int(rng, 3) - 1;
    if (sizes[i] + shift >= min_size && sizes[i + 1] - shift >= min_size) {
      sizes[i] += shift;
      sizes[i + 1] -= shift;
    }
  }
  return sizes;
}

// Start offsets of rooms of these sizes with bands of `band` between them.
std::vector<int> offsets(const std::vector<int>& sizes, int band) {
  std::vector<int> out;
  int at = 0;
  for (int size : sizes) {
    out.push_back(at);
    at += size + band;
  }
  return out;
}

// `count` positions in [0, length), sorted, any two at least 2 apart, uniform over such sets:
// `count` of the length - count + 1 slots, spread out by their rank.
std::vector<int> spaced_positions(int length, int count, std::mt19937_64& rng) {
  std::vector<int> picked = draw_distinct(length - count + 1, count, rng);
  std::sort(picked.begin(), picked.end());
  for (int i = 0; i < count; ++i) picked[i] += i;
  return picked;
}

// The causes of one segment's doorways, distinct.
std::vector<int> doorway_causes(const MapSpec& spec, std::mt19937_64& rng) {
  const RoomsLayout& r = spec.rooms;
  if (r.doorway_pairs.empty()) return draw_distinct(spec.num_causes, r.doorways, rng);
  const CausePair& p =
      r.doorway_pairs[internal::uniform_int(rng, static_cast<int>(r.doorway_pairs.size()))];
  if (internal::uniform_int(rng, 2) == 0) return {p[0], p[1]};
  return {p[1], p[0]};
}

Map paint_rooms(const MapSpec& spec, std::uint64_t seed, const RoomsPlan& plan) {
  Map map;
  map.width = spec.width;
  map.height = spec.height;
  map.num_causes = spec.num_causes;
  map.seed = seed;
  map.hazard.assign(static_cast<std::size_t>(map.num_cells()), 0);
  const auto fill = [&map](const RoomRect& r, int hazard_class) {
    for (int y = r.y; y < r.y + r.height; ++y) {
      for (int x = r.x; x < r.x + r.width; ++x) {
        map.hazard[static_cast<std::size_t>(y) * map.width + x] =
            static_cast<std::uint8_t>(hazard_class);
      }
    }
  };
  // Rooms, bands and band crossings tile the grid; rooms are the cells left at 0.
  const int band = spec.rooms.band;
  const auto band_of = [&](const BandSegment& s) {
    const RoomRect& a = plan.rooms[s.room_a];
    return a.y == plan.rooms[s.room_b].y ? RoomRect{a.x + a.width, a.y, band, a.height}
                                         : RoomRect{a.x, a.y + a.height, a.width, band};
  };
  for (const BandSegment& s : plan.segments) fill(band_of(s), s.cause + 1);
  for (const BandCrossing& c : plan.crossings) fill(c.rect, c.cause + 1);
  for (const Doorway& d : plan.doorways) {
    const BandSegment& s = plan.segments[d.segment];
    const RoomRect b = band_of(s);
    const bool across_x = plan.rooms[s.room_a].y == plan.rooms[s.room_b].y;
    fill(across_x ? RoomRect{b.x, d.cell.y, band, 1} : RoomRect{d.cell.x, b.y, 1, band}, 0);
    fill({d.cell.x, d.cell.y, 1, 1}, d.cause + 1);
  }
  map.start_cells = plan.start_cells;
  map.target_density = map.hazard_fraction();
  return map;
}

template <typename T>
std::string str(const T& v) {
  std::ostringstream o;
  o << v;
  return o.str();
}

// Marks every safe cell 4-connected to `from` (which must be safe), skipping `blocked`.
int flood_safe(const Map& map, int from, int blocked, std::vector<std::uint8_t>& seen,
               std::vector<int>& queue) {
  std::fill(seen.begin(), seen.end(), 0);
  queue.clear();
  queue.push_back(from);
  seen[from] = 1;
  int reached = 0;
  for (std::size_t head = 0; head < queue.size(); ++head) {
    const int c = queue[head];
    ++reached;
    const int x = c % map.width, y = c / map.width;
    const std::array<int, 4> nx{x, x, x - 1, x + 1}, ny{y - 1, y + 1, y, y};
    for (int d = 0; d < 4; ++d) {
      if (nx[d] < 0 || ny[d] < 0 || nx[d] >= map.width || ny[d] >= map.height) continue;
      const int n = ny[d] * map.width + nx[d];
      if (n == blocked || seen[n] || map.hazard[n] != 0) continue;
      seen[n] = 1;
      queue.push_back(n);
    }
  }
  return reached;
}

// True if the safe 4-neighbours of c are connected through the safe cells of its 8-neighbour
// ring, a sufficient condition for turning c into a hazard without splitting the safe region.
bool locally_simple(const Map& map, int x, int y) {
  // Ring in circular order; even positions are the 4-neighbours.
  static constexpr std::array<int, 8> dx{0, 1, 1, 1, 0, -1, -1, -1};
  static constexpr std::array<int, 8> dy{-1, -1, 0, 1, 1, 1, 0, -1};
  std::array<bool, 8> safe{};
  int safe4 = 0;
  for (int i = 0; i < 8; ++i) {
    const Cell c{x + dx[i], y + dy[i]};
    safe[i] = map.inside(c) && map.at(c) == 0;
    if (i % 2 == 0 && safe[i]) ++safe4;
  }
  if (safe4 <= 1) return true;
  // Count the runs of consecutive safe ring cells that contain a 4-neighbour; moving around the
  // ring between consecutive cells is a 4-step.
  int start = -1;
  for (int i = 0; i < 8; ++i) {
    if (!safe[i]) {
      start = i;
      break;
    }
  }
  if (start < 0) return true;  // the whole ring is safe
  int runs_with_neighbour = 0;
  bool in_run = false, run_has_neighbour = false;
  for (int k = 1; k <= 8; ++k) {
    const int i = (start + k) % 8;
    if (safe[i]) {
      if (!in_run) {
        in_run = true;
        run_has_neighbour = false;
      }
      if (i % 2 == 0) run_has_neighbour = true;
    } else if (in_run) {
      in_run = false;
      if (run_has_neighbour) ++runs_with_neighbour;
    }
  }
  return runs_with_neighbour <= 1;
}

}  // namespace

char class_char(int hazard_class) {
  if (hazard_class < 0 || hazard_class >= static_cast<int>(kClassChars.size())) return '?';
  return kClassChars[static_cast<std::size_t>(hazard_class)];
}

int Map::num_safe() const {
  return static_cast<int>(std::count(hazard.begin(), hazard.end(), std::uint8_t{0}));
}

double Map::hazard_fraction() const {
  return num_cells() == 0 ? 0.0 : static_cast<double>(num_hazards()) / num_cells();
}

std::uint64_t Map::fingerprint() const {
  std::uint64_t h = 1469598103934665603ULL;
  auto mix = [&h](std::uint64_t v) {
    for (int i = 0; i < 8; ++i) {
      h ^= (v >> (8 * i)) & 0xff;
      h *= 1099511628211ULL;
    }
  };
  mix(static_cast<std::uint64_t>(width));
  mix(static_cast<std::uint64_t>(height));
  for (std::uint8_t v : hazard) mix(v);
  for (const Cell& c : start_cells) mix((static_cast<std::uint64_t>(c.x) << 32) | c.y);
  return h;
}

std::string Map::check() const {
  if (width < 1 || height < 1) return "size " + str(width) + "x" + str(height) + ", expected >= 1x1";
  if (static_cast<int>(hazard.size()) != width * height) {
    return "hazard has " + str(hazard.size()) + " cells, expected " + str(width * height);
  }
  if (num_causes < 0 || num_causes > 35) {
    return "num_causes = " + str(num_causes) + ", expected 0 to 35";
  }
  for (int i = 0; i < width * height; ++i) {
    if (hazard[i] > num_causes) {
      return "cell (" + str(i % width) + ", " + str(i / width) + ") has class " +
             str(int{hazard[i]}) + ", expected 0 to num_causes = " + str(num_causes);
    }
  }
  if (start_cells.empty()) return "no start cells";
  std::vector<std::uint8_t> used(hazard.size(), 0);
  for (const Cell& c : start_cells) {
    const std::string name = "start cell (" + str(c.x) + ", " + str(c.y) + ")";
    if (!inside(c)) return name + " is outside the " + str(width) + "x" + str(height) + " grid";
    if (at(c) != 0) return name + " is a hazard of class " + str(at(c)) + ", expected safe";
    auto& u = used[static_cast<std::size_t>(c.y) * width + c.x];
    if (u) return name + " is listed twice";
    u = 1;
  }
  return "";
}

Map map_from_rows(const std::vector<std::string>& rows, int num_causes, std::vector<Cell> starts) {
  if (rows.empty()) throw std::invalid_argument("map rows: no rows");
  Map m;
  m.height = static_cast<int>(rows.size());
  m.width = static_cast<int>(rows[0].size());
  m.num_causes = num_causes;
  m.hazard.reserve(static_cast<std::size_t>(m.width) * m.height);
  for (int y = 0; y < m.height; ++y) {
    if (static_cast<int>(rows[y].size()) != m.width) {
      throw std::invalid_argument("map rows: row " + str(y) + " has " + str(rows[y].size()) +
                                  " cells, expected " + str(m.width) + " like row 0");
    }
    for (int x = 0; x < m.width; ++x) {
      const auto pos = kClassChars.find(rows[y][x]);
      if (pos == std::string_view::npos || static_cast<int>(pos) > num_causes) {
        throw std::invalid_argument(
            "map rows: row " + str(y) + ", column " + str(x) + ": '" + std::string(1, rows[y][x]) +
            "' is not '.' or a hazard class 1.." + str(num_causes) + " ('1'-'9', 'A'-'Z')");
      }
      m.hazard.push_back(static_cast<std::uint8_t>(pos));
    }
  }
  if (starts.empty()) {
    for (int y = 0; y < m.height; ++y) {
      for (int x = 0; x < m.width; ++x) {
        if (m.at(x, y) == 0) starts.push_back({x, y});
      }
    }
  }
  m.start_cells = std::move(starts);
  const std::string problem = m.check();
  if (!problem.empty()) throw std::invalid_argument("map rows: " + problem);
  return m;
}

std::vector<std::string> map_to_rows(const Map& map) {
  std::vector<std::string> rows(static_cast<std::size_t>(map.height), std::string());
  for (int y = 0; y < map.height; ++y) {
    for (int x = 0; x < map.width; ++x) rows[y].push_back(class_char(map.at(x, y)));
  }
  return rows;
}

bool MapSpec::is_valid(std::string* error) const {
  auto fail = [error](const std::string& m) {
    if (error) *error = m;
    return false;
  };
  if (width < 1 || height < 1) return fail("map size " + str(width) + "x" + str(height) + ", expected >= 1x1");
  const int max_side = layout == MapLayout::kRegions ? kMaxRegionsSide : kMaxMapSide;
  if (width > max_side || height > max_side) {
    return fail("map size " + str(width) + "x" + str(height) + ", expected at most " +
                str(max_side) + "x" + str(max_side) + " for the " +
                (layout == MapLayout::kRegions
                     ? "regions layout (its generation time grows with the square of the cells; "
                       "the rooms layout goes to " + str(kMaxMapSide) + ")"
                     : std::string("rooms layout")));
  }
  if (!(density >= 0.0 && density <= 1.0)) {
    return fail("density = " + str(density) + ", expected a fraction in [0, 1]");
  }
  if (num_causes < 1 || num_causes > 35) {
    return fail("num_causes = " + str(num_causes) + ", expected 1 to 35");
  }
  // At most the grid's cells, so that the start region's side (its square root) stays small.
  if (num_start_cells < 1 || num_start_cells > width * height) {
    return fail("num_start_cells = " + str(num_start_cells) + ", expected 1 to " +
                str(width * height) + " (the cells of the grid)");
  }
  const int side = start_side(*this);
  if (side > width || side > height) {
    return fail(str(num_start_cells) + " start cells need a start region of " + str(side) + "x" +
                str(side) + " cells, which does not fit in the " + str(width) + "x" +
                str(height) + " grid");
  }
  if (cluster_min < 1) return fail("cluster_min = " + str(cluster_min) + ", expected >= 1");
  if (cluster_max < cluster_min) {
    return fail("cluster_max = " + str(cluster_max) + ", expected >= cluster_min = " +
                str(cluster_min));
  }
  if (!cause_weights.empty()) {
    if (static_cast<int>(cause_weights.size()) != num_causes) {
      return fail("cause_weights has " + str(cause_weights.size()) + " entries, expected " +
                  str(num_causes));
    }
    double sum = 0.0;
    for (double w : cause_weights) {
      if (!(w >= 0.0 && std::isfinite(w))) {
        return fail("cause_weights: " + str(w) + " is not a finite weight >= 0");
      }
      sum += w;
    }
    if (!(sum > 0.0)) return fail("cause_weights sum to 0");
  }
  if (layout == MapLayout::kRooms) {
    std::string problem;
    if (!rooms.is_valid(num_causes, &problem)) return fail(problem);
    const int need = min_room_side(*this);
    for (const auto& [axis, length, count] :
         {std::tuple{"width", width, rooms.columns}, std::tuple{"height", height, rooms.rows}}) {
      if (length - (count - 1) * rooms.band < count * need) {
        return fail("rooms: a " + std::string(axis) + " of " + str(length) + " cells with " +
                    str(count) + " room(s) and bands of " + str(rooms.band) +
                    " leaves rooms narrower than " + str(need) +
                    " cells (the start region's side, and " + str(rooms.doorways) +
                    " doorway(s) one cell apart)");
      }
    }
  }
  return true;
}

MapSpec map_spec(const EnvConfig& config) {
  MapSpec spec;
  spec.width = config.width;
  spec.height = config.height;
  spec.density = config.density;
  spec.num_causes = config.truth.num_causes();
  spec.num_start_cells = config.num_agents;
  spec.cluster_min = config.cluster_min;
  spec.cluster_max = config.cluster_max;
  spec.layout = config.layout;
  spec.rooms = config.rooms;
  return spec;
}

RoomsPlan rooms_plan(const MapSpec& spec, std::uint64_t seed) {
  std::string error;
  if (!spec.is_valid(&error)) throw std::invalid_argument("map spec: " + error);
  if (spec.layout != MapLayout::kRooms) {
    throw std::invalid_argument("rooms_plan: the spec's layout is " +
                                std::string(to_string(spec.layout)) + ", not rooms");
  }
  std::mt19937_64 rng(internal::splitmix64(seed));
  const RoomsLayout& r = spec.rooms;
  const int need = min_room_side(spec);
  const std::vector<int> widths = split_axis(spec.width, r.columns, r.band, need, rng);
  const std::vector<int> heights = split_axis(spec.height, r.rows, r.band, need, rng);
  const std::vector<int> xs = offsets(widths, r.band), ys = offsets(heights, r.band);
  RoomsPlan plan;
  for (int row = 0; row < r.rows; ++row) {
    for (int col = 0; col < r.columns; ++col) {
      plan.rooms.push_back({xs[col], ys[row], widths[col], heights[row]});
    }
  }
  const auto room = [&](int col, int row) { return row * r.columns + col; };
  // Segments between left and right neighbours, then between upper and lower ones.
  for (int row = 0; row < r.rows; ++row) {
    for (int col = 0; col + 1 < r.columns; ++col) {
      plan.segments.push_back({room(col, row), room(col + 1, row), 0});
    }
  }
  for (int col = 0; col < r.columns; ++col) {
    for (int row = 0; row + 1 < r.rows; ++row) {
      plan.segments.push_back({room(col, row), room(col, row + 1), 0});
    }
  }
  for (int row = 0; row + 1 < r.rows; ++row) {
    for (int col = 0; col + 1 < r.columns; ++col) {
      const RoomRect& a = plan.rooms[room(col, row)];
      plan.crossings.push_back({{a.x + a.width, a.y + a.height, r.band, r.band},
                                internal::uniform_int(rng, spec.num_causes)});
    }
  }
  for (int s = 0; s < static_cast<int>(plan.segments.size()); ++s) {
    const RoomRect& a = plan.rooms[plan.segments[s].room_a];
    const bool across_x = a.y == plan.rooms[plan.segments[s].room_b].y;
    const std::vector<int> at = spaced_positions(across_x ? a.height : a.width, r.doorways, rng);
    const std::vector<int> causes = doorway_causes(spec, rng);
    // The band is of a cause none of its doorways has, when one is left, so a doorway shows.
    std::vector<int> others;
    for (int k = 0; k < spec.num_causes; ++k) {
      if (std::find(causes.begin(), causes.end(), k) == causes.end()) others.push_back(k);
    }
    plan.segments[s].cause = others.empty()
                                 ? internal::uniform_int(rng, spec.num_causes)
                                 : others[internal::uniform_int(rng, static_cast<int>(others.size()))];
    for (int d = 0; d < r.doorways; ++d) {
      const Cell cell = across_x ? Cell{a.x + a.width + r.band / 2, a.y + at[d]}
                                 : Cell{a.x + at[d], a.y + a.height + r.band / 2};
      plan.doorways.push_back({cell, causes[d], s});
    }
  }
  plan.start_room = internal::uniform_int(rng, static_cast<int>(plan.rooms.size()));
  const RoomRect& start = plan.rooms[plan.start_room];
  const int side = start_side(spec);
  const int sx = start.x + internal::uniform_int(rng, start.width - side + 1);
  const int sy = start.y + internal::uniform_int(rng, start.height - side + 1);
  for (int y = sy; y < sy + side; ++y) {
    for (int x = sx; x < sx + side; ++x) plan.start_cells.push_back({x, y});
  }
  return plan;
}

std::vector<CausePair> mismatched_cause_pairs(const semantics::Tables& truth,
                                              const semantics::Tables& prior) {
  if (truth.schema.cause_ids != prior.schema.cause_ids) {
    throw std::invalid_argument("mismatched cause pairs: the prior's causes (" +
                                std::to_string(prior.num_causes()) +
                                ") are not the truth's, in the same order");
  }
  return mismatched_cause_pairs(class_risk_weights(truth), class_risk_weights(prior));
}

std::vector<CausePair> mismatched_cause_pairs(const std::vector<double>& t,
                                              const std::vector<double>& p) {
  if (t.size() != p.size() || t.empty()) {
    throw std::invalid_argument("mismatched cause pairs: " + std::to_string(t.size()) + " and " +
                                std::to_string(p.size()) + " class prices, expected equal counts");
  }
  std::vector<CausePair> pairs;
  for (std::size_t a = 1; a < t.size(); ++a) {
    for (std::size_t b = a + 1; b < t.size(); ++b) {
      if ((t[a] - t[b]) * (p[a] - p[b]) < 0.0) {
        pairs.push_back({static_cast<int>(a) - 1, static_cast<int>(b) - 1});
      }
    }
  }
  return pairs;
}

Map generate_map(const MapSpec& spec, std::uint64_t seed) {
  std::string error;
  if (!spec.is_valid(&error)) throw std::invalid_argument("map spec: " + error);
  if (spec.layout == MapLayout::kRooms) return paint_rooms(spec, seed, rooms_plan(spec, seed));
  std::mt19937_64 rng(internal::splitmix64(seed));
  const int w = spec.width, h = spec.height, cells = w * h;

  Map map;
  map.width = w;
  map.height = h;
  map.num_causes = spec.num_causes;
  map.seed = seed;
  map.target_density = spec.density;
  map.hazard.assign(static_cast<std::size_t>(cells), 0);

  const int side = start_side(spec);
  const int sx = internal::uniform_int(rng, w - side + 1);
  const int sy = internal::uniform_int(rng, h - side + 1);
  std::vector<std::uint8_t> reserved(static_cast<std::size_t>(cells), 0);
  for (int y = sy; y < sy + side; ++y) {
    for (int x = sx; x < sx + side; ++x) {
      reserved[y * w + x] = 1;
      map.start_cells.push_back({x, y});
    }
  }
  const int anchor = sy * w + sx;

  std::vector<double> cumulative;
  double total = 0.0;
  for (int k = 0; k < spec.num_causes; ++k) {
    total += spec.cause_weights.empty() ? 1.0 : spec.cause_weights[k];
    cumulative.push_back(total);
  }
  auto draw_class = [&]() {
    const double u = internal::uniform01(rng) * total;
    for (int k = 0; k < spec.num_causes; ++k) {
      if (u < cumulative[k]) return k + 1;
    }
    return spec.num_causes;
  };

  const int target =
      std::min(static_cast<int>(std::lround(spec.density * cells)), cells - side * side);
  int count = 0;
  int safe = cells;
  std::vector<std::uint8_t> seen(static_cast<std::size_t>(cells));
  std::vector<int> queue, frontier;
  queue.reserve(static_cast<std::size_t>(cells));

  auto can_take = [&](int c) {
    if (map.hazard[c] != 0 || reserved[c]) return false;
    if (locally_simple(map, c % w, c / w)) return true;
    return flood_safe(map, anchor, c, seen, queue) == safe - 1;
  };

  const int max_regions = 20 * cells + 100;
  for (int attempt = 0; attempt < max_regions && count < target; ++attempt) {
    const int seed_cell = internal::uniform_int(rng, cells);
    if (map.hazard[seed_cell] != 0 || reserved[seed_cell]) continue;
    const int size = spec.cluster_min +
                     internal::uniform_int(rng, spec.cluster_max - spec.cluster_min + 1);
    const int k = draw_class();
    frontier.clear();
    frontier.push_back(seed_cell);
    int grown = 0;
    while (!frontier.empty() && grown < size && count < target) {
      const std::size_t pick =
          static_cast<std::size_t>(internal::uniform_int(rng, static_cast<int>(frontier.size())));
      const int c = frontier[pick];
      frontier[pick] = frontier.back();
      frontier.pop_back();
      if (!can_take(c)) continue;
      map.hazard[c] = static_cast<std::uint8_t>(k);
      ++count;
      --safe;
      ++grown;
      const int x = c % w, y = c / w;
      if (y > 0) frontier.push_back(c - w);
      if (y < h - 1) frontier.push_back(c + w);
      if (x > 0) frontier.push_back(c - 1);
      if (x < w - 1) frontier.push_back(c + 1);
    }
  }
  return map;
}

std::vector<std::uint8_t> cells_needing_crossing(const Map& map) {
  const int cells = map.num_cells();
  std::vector<std::uint8_t> reached(static_cast<std::size_t>(cells), 0), seen(reached.size(), 0);
  std::vector<int> queue;
  for (const Cell& s : map.start_cells) {
    if (!map.inside(s) || map.at(s) != 0) continue;
    const int c = s.y * map.width + s.x;
    if (reached[c]) continue;
    flood_safe(map, c, -1, seen, queue);
    for (int i = 0; i < cells; ++i) reached[i] |= seen[i];
  }
  for (int i = 0; i < cells; ++i) reached[i] = map.hazard[i] == 0 && !reached[i];
  return reached;
}

bool all_safe_reachable(const Map& map) {
  if (map.start_cells.empty() || map.hazard.empty()) return false;
  for (const Cell& s : map.start_cells) {
    if (!map.inside(s) || map.at(s) != 0) return false;
  }
  const std::vector<std::uint8_t> cut_off = cells_needing_crossing(map);
  return std::find(cut_off.begin(), cut_off.end(), std::uint8_t{1}) == cut_off.end();
}

MapSet generate_map_set(const MapSpec& spec, std::uint64_t seed_base, int count, std::string name) {
  if (count < 1) throw std::invalid_argument("map set: count = " + str(count) + ", expected >= 1");
  MapSet set;
  set.name = name.empty() ? "seeds " + str(seed_base) + ".." + str(seed_base + count - 1)
                          : std::move(name);
  set.maps.reserve(static_cast<std::size_t>(count));
  for (int i = 0; i < count; ++i) set.maps.push_back(generate_map(spec, seed_base + i));
  return set;
}

MapSet training_maps(const MapSpec& spec) {
  return generate_map_set(spec, kTrainingSeedBase, kTrainingMapCount, "train");
}

MapSet held_out_maps(const MapSpec& spec, int split, int count) {
  return generate_map_set(spec, held_out_seed_base(split), count, "held-out-" + str(split));
}

std::shared_ptr<const MapSet> maps_for(const EnvConfig& config) {
  if (config.maps) return config.maps;
  return std::make_shared<const MapSet>(
      generate_map_set(map_spec(config), config.map_seed_base, config.num_maps));
}

}  // namespace fmea::env
