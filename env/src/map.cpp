#include "fmea/env/map.hpp"

#include "random.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <sstream>
#include <stdexcept>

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
  if (!(density >= 0.0 && density <= 1.0)) {
    return fail("density = " + str(density) + ", expected a fraction in [0, 1]");
  }
  if (num_causes < 1 || num_causes > 35) {
    return fail("num_causes = " + str(num_causes) + ", expected 1 to 35");
  }
  if (num_start_cells < 1) {
    return fail("num_start_cells = " + str(num_start_cells) + ", expected >= 1");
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
  return spec;
}

Map generate_map(const MapSpec& spec, std::uint64_t seed) {
  std::string error;
  if (!spec.is_valid(&error)) throw std::invalid_argument("map spec: " + error);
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

bool all_safe_reachable(const Map& map) {
  if (map.start_cells.empty() || map.hazard.empty()) return false;
  const int cells = map.num_cells();
  std::vector<std::uint8_t> reached(static_cast<std::size_t>(cells), 0), seen(reached.size());
  std::vector<int> queue;
  for (const Cell& s : map.start_cells) {
    if (!map.inside(s) || map.at(s) != 0) return false;
    const int c = s.y * map.width + s.x;
    if (reached[c]) continue;
    flood_safe(map, c, -1, seen, queue);
    for (int i = 0; i < cells; ++i) reached[i] |= seen[i];
  }
  for (int i = 0; i < cells; ++i) {
    if (map.hazard[i] == 0 && !reached[i]) return false;
  }
  return true;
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
