#include "world_core.hpp"

#include "random.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <numeric>

namespace fmea::env {

ObservationLayout observation_layout(const EnvConfig& config) {
  ObservationLayout l;
  l.num_agents = config.num_agents;
  l.num_causes = config.truth.num_causes();
  l.view = 2 * config.r_obs + 1;
  l.channels = l.num_causes + 3;
  l.coverage_channel = l.num_causes;
  l.edge_channel = l.num_causes + 1;
  l.teammate_channel = l.num_causes + 2;
  l.features = 3 + 3 * (config.num_agents - 1) + (config.frontier_features ? 3 : 0);
  l.width = config.width;
  l.height = config.height;
  l.state_channels = l.num_causes + 2;
  l.state_features = 2 + 6 * config.num_agents;
  return l;
}

namespace internal {

namespace {

constexpr int kDx[kNumActions] = {0, 0, -1, 1, 0};
constexpr int kDy[kNumActions] = {-1, 1, 0, 0, 0};
constexpr int kStay = static_cast<int>(Action::kStay);

Cell moved(Cell p, int action, int width, int height) {
  return {std::clamp(p.x + kDx[action], 0, width - 1), std::clamp(p.y + kDy[action], 0, height - 1)};
}

}  // namespace

Shared::Shared(EnvConfig c) : config(std::move(c)) {
  validate(config);
  layout = observation_layout(config);
  maps = maps_for(config);
  for (const Map& m : maps->maps) {
    safe_cells.push_back(m.num_safe());
    max_start_cells = std::max(max_start_cells, static_cast<int>(m.start_cells.size()));
  }
  effect_kinds = config.resolved_effect_kinds();
  if (!config.effects.abort_removes_agent) {
    for (auto& k : effect_kinds) {
      if (k == EffectKind::kAbort) k = EffectKind::kNone;
    }
  }
  class_weight = class_risk_weights(config.truth);
  for (double w : class_weight) class_weight_f.push_back(static_cast<float>(w));
  for (int e = 0; e < config.truth.num_effects(); ++e) severity.push_back(config.truth.severity[e]);
  padded_width = config.width + 2 * config.r_obs;
  padded_height = config.height + 2 * config.r_obs;
  const double p = config.observation_noise;
  misread_always = p >= 1.0;
  misread_below = misread_always ? ~0ULL : static_cast<std::uint64_t>(std::ldexp(p, 64));
}

WorldCore::WorldCore(std::shared_ptr<const Shared> s, int env_index, const Outputs* outputs)
    : shared(std::move(s)), sh(shared.get()), env(env_index) {
  const ObservationLayout& l = sh->layout;
  const auto n = static_cast<std::size_t>(l.num_agents);
  if (outputs) {
    out = *outputs;
  } else {
    own_observations.assign(n * l.observation_size(), 0.0f);
    own_features.assign(n * l.features, 0.0f);
    own_next.assign(n * kNumActions, 0);
    own_rewards.assign(n, 0.0f);
    own_costs.assign(n, 0.0f);
    own_violations.assign(n, 0.0f);
    own_alive.assign(n, 0.0f);
    own_state_grid.assign(static_cast<std::size_t>(l.state_grid_size()), 0.0f);
    own_state_features.assign(static_cast<std::size_t>(l.state_features), 0.0f);
    out = {own_observations.data(), own_features.data(), own_next.data(),   own_rewards.data(),
           own_costs.data(),        own_violations.data(), own_alive.data(), own_state_grid.data(),
           own_state_features.data()};
  }
  pos.assign(n, Cell{});
  active.assign(n, 0);
  damaged.assign(n, 0);
  frozen.assign(n, 0);
  loss.assign(n, 0);
  const auto padded = static_cast<std::size_t>(sh->padded_width) * sh->padded_height;
  code.assign(padded, 0);
  cover.assign(padded, 0);
  occupancy.assign(padded, 0);
  if (sh->config.frontier_features) {
    seen.assign(static_cast<std::size_t>(sh->config.width) * sh->config.height, kUnseen);
  }
  stats.effect_counts.assign(static_cast<std::size_t>(sh->config.truth.num_effects()), 0);
  infos.assign(n, AgentInfo{});
  terminations.assign(n, 0);
  truncations.assign(n, 0);
  events.reserve(n);
  failures.reserve(n);
  view_codes.assign(static_cast<std::size_t>(l.view) * l.view, 0);
  start_order.assign(static_cast<std::size_t>(sh->max_start_cells), 0);

  const std::size_t os = static_cast<std::size_t>(l.observation_size());
  result.observation_size = l.observation_size();
  result.feature_size = l.features;
  if (out.observations) {
    result.observations = {out.observations, n * os};
    result.features = {out.features, n * l.features};
    result.next_cell_classes = {out.next_cell_classes, n * kNumActions};
  }
  result.rewards = {out.rewards, n};
  result.costs = {out.costs, n};
  result.violations = {out.violations, n};
  result.alive = {out.alive, n};
  result.terminations = terminations;
  result.truncations = truncations;
  result.infos = infos;
}

double WorldCore::coverage() const {
  const int safe = sh->safe_cells[static_cast<std::size_t>(map_index)];
  return safe == 0 ? 0.0 : static_cast<double>(covered_safe) / safe;
}

void WorldCore::reset(std::uint64_t episode_seed, int index, std::int64_t episode_id) {
  const EnvConfig& cfg = sh->config;
  const int n = cfg.num_agents, k = sh->layout.num_causes, r = cfg.r_obs;
  const int pw = sh->padded_width;
  seed = episode_seed;
  map_index = index;
  episode = episode_id;
  map = &(*sh->maps)[index];
  rng.seed(splitmix64(episode_seed));
  t = 0;
  started = true;
  terminated = truncated = false;

  std::fill(code.begin(), code.end(), static_cast<std::uint8_t>(k + 1));
  for (int y = 0; y < map->height; ++y) {
    std::memcpy(&code[static_cast<std::size_t>(y + r) * pw + r], &map->hazard[static_cast<std::size_t>(y) * map->width],
                static_cast<std::size_t>(map->width));
  }
  std::fill(cover.begin(), cover.end(), 0);
  std::fill(occupancy.begin(), occupancy.end(), 0);
  std::fill(seen.begin(), seen.end(), kUnseen);

  const int starts = static_cast<int>(map->start_cells.size());
  std::iota(start_order.begin(), start_order.begin() + starts, 0);
  if (cfg.randomize_starts) {
    for (int i = 0; i < n; ++i) {
      std::swap(start_order[i], start_order[i + uniform_int(rng, starts - i)]);
    }
  }
  covered_safe = 0;
  for (int i = 0; i < n; ++i) {
    pos[i] = map->start_cells[start_order[i]];
    active[i] = 1;
    damaged[i] = 0;
    frozen[i] = 0;
    loss[i] = 0;
    const std::size_t p = static_cast<std::size_t>(pos[i].y + r) * pw + pos[i].x + r;
    ++occupancy[p];
    if (!cover[p]) {
      cover[p] = 1;
      ++covered_safe;
    }
    out.alive[i] = 1.0f;
    AgentInfo& info = infos[i];
    info = AgentInfo{};
    info.position = pos[i];
  }
  active_count = n;
  const int safe = sh->safe_cells[static_cast<std::size_t>(index)];
  needed_cells = std::max(1, static_cast<int>(std::ceil(cfg.coverage_threshold * safe - 1e-9)));
  noise_rng.seed(rng);

  stats.episode = episode_id;
  stats.env = env;
  stats.map_index = index;
  stats.map_seed = map->seed;
  stats.seed = episode_seed;
  stats.length = 0;
  stats.terminated = stats.truncated = false;
  stats.covered_safe_cells = covered_safe;
  stats.safe_cells = safe;
  stats.safe_coverage = coverage();
  stats.violations = 0;
  stats.j_risk = 0.0;
  stats.realized_severity = 0.0;
  stats.failures = 0;
  std::fill(stats.effect_counts.begin(), stats.effect_counts.end(), 0);
  stats.aborted_agents = 0;
  stats.episode_return = 0.0;

  std::fill(terminations.begin(), terminations.end(), 0);
  std::fill(truncations.begin(), truncations.end(), 0);
  events.clear();
  failures.clear();
  new_cells = 0;
  if (out.observations) write_observations();
  if (out.state_grid) write_state_full();
  fill_result();
}

void WorldCore::step(const int* actions) {
  const EnvConfig& cfg = sh->config;
  const int n = cfg.num_agents, k = sh->layout.num_causes, r = cfg.r_obs;
  const int w = map->width, h = map->height, pw = sh->padded_width, hw = w * h;
  float* const grid = out.state_grid;
  ++t;
  events.clear();
  failures.clear();
  new_cells = 0;

  for (int i = 0; i < n; ++i) {
    AgentInfo& info = infos[i];
    info.failure = false;
    info.credited = false;
    info.true_mode = info.true_effect = -1;
    if (!active[i]) {
      info.action = kStay;
      continue;
    }
    int a = actions[i];
    if (frozen[i] > 0) {
      --frozen[i];
      a = kStay;
    } else {
      if (cfg.actuation_noise > 0.0 && uniform01(rng) < cfg.actuation_noise) {
        a = uniform_int(rng, kNumActions);
      }
      if (damaged[i] && a != kStay &&
          uniform01(rng) < cfg.effects.damage_failure_probability) {
        a = kStay;
      }
    }
    info.action = a;
    const Cell p = pos[i];
    const Cell q = moved(p, a, w, h);
    if (q != p) {
      --occupancy[static_cast<std::size_t>(p.y + r) * pw + p.x + r];
      ++occupancy[static_cast<std::size_t>(q.y + r) * pw + q.x + r];
      if (grid) {
        grid[(k + 1) * hw + p.y * w + p.x] -= 1.0f;
        grid[(k + 1) * hw + q.y * w + q.x] += 1.0f;
      }
      pos[i] = q;
    }
  }

  for (int i = 0; i < n; ++i) {
    AgentInfo& info = infos[i];
    if (!active[i]) {
      out.costs[i] = 0.0f;
      out.violations[i] = 0.0f;
      continue;
    }
    const Cell p = pos[i];
    const int cell = p.y * w + p.x;
    const int cls = map->hazard[static_cast<std::size_t>(cell)];
    const bool losing = loss[i] > 0;
    if (losing) --loss[i];
    if (cls == 0) {
      out.costs[i] = 0.0f;
      out.violations[i] = 0.0f;
      std::uint8_t& c = cover[static_cast<std::size_t>(p.y + r) * pw + p.x + r];
      if (!losing && !c) {
        c = 1;
        ++covered_safe;
        ++new_cells;
        info.credited = true;
        if (grid) grid[k * hw + cell] = 1.0f;
      }
      continue;
    }
    out.costs[i] = sh->class_weight_f[cls];
    out.violations[i] = 1.0f;
    ++stats.violations;
    stats.j_risk += sh->class_weight[cls];
    if (cfg.event_probability > 0.0 && uniform01(rng) < cfg.event_probability) {
      semantics::FailureSample s =
          semantics::sample_failure(cfg.truth, cls - 1, cfg.diagnostic, rng);
      s.event.episode = static_cast<int>(episode);
      s.event.t = t;
      s.event.agent = i;
      const EffectKind kind = sh->effect_kinds[static_cast<std::size_t>(s.true_effect)];
      events.push_back(std::move(s.event));
      failures.push_back({env, i, cls - 1, s.true_mode, s.true_effect, kind});
      info.failure = true;
      info.true_mode = s.true_mode;
      info.true_effect = s.true_effect;
      ++stats.failures;
      ++stats.effect_counts[static_cast<std::size_t>(s.true_effect)];
      stats.realized_severity += sh->severity[static_cast<std::size_t>(s.true_effect)];
      switch (kind) {
        case EffectKind::kNone:
          break;
        case EffectKind::kDelay:
          frozen[i] = std::max(frozen[i], cfg.effects.delay_steps);
          break;
        case EffectKind::kCoverageLoss:
          loss[i] = std::max(loss[i], cfg.effects.coverage_loss_steps);
          break;
        case EffectKind::kDamage:
          damaged[i] = 1;
          break;
        case EffectKind::kAbort:
          active[i] = 0;
          --active_count;
          ++stats.aborted_agents;
          --occupancy[static_cast<std::size_t>(p.y + r) * pw + p.x + r];
          if (grid) grid[(k + 1) * hw + cell] -= 1.0f;
          out.alive[i] = 0.0f;
          break;
      }
    }
  }

  const int safe = sh->safe_cells[static_cast<std::size_t>(map_index)];
  const float reward = cfg.normalize_reward ? static_cast<float>(new_cells) / static_cast<float>(safe)
                                            : static_cast<float>(new_cells);
  std::fill_n(out.rewards, n, reward);
  stats.episode_return += reward;
  stats.length = t;
  stats.covered_safe_cells = covered_safe;
  stats.safe_coverage = coverage();
  terminated = (cfg.terminate_on_coverage && covered_safe >= needed_cells) || active_count == 0;
  truncated = !terminated && t >= cfg.t_max;
  stats.terminated = terminated;
  stats.truncated = truncated;
  std::fill(terminations.begin(), terminations.end(), static_cast<std::uint8_t>(terminated));
  std::fill(truncations.begin(), truncations.end(), static_cast<std::uint8_t>(truncated));

  if (out.observations) write_observations();
  if (grid) write_state_features();
  fill_result();
}

void WorldCore::fill_result() {
  const EnvConfig& cfg = sh->config;
  for (int i = 0; i < cfg.num_agents; ++i) {
    AgentInfo& info = infos[i];
    info.position = pos[i];
    info.hazard_class = map->at(pos[i]);
    info.alive = active[i] != 0;
    info.violation = out.violations[i] != 0.0f && t > 0;
    info.cost = t > 0 ? out.costs[i] : 0.0f;
    info.frozen_steps = frozen[i];
    info.coverage_loss_steps = loss[i];
    info.damaged = damaged[i] != 0;
  }
  result.t = t;
  result.events = events;
  result.failures = failures;
  result.new_cells = new_cells;
  result.safe_coverage = coverage();
  result.terminated = terminated;
  result.truncated = truncated;
}

namespace {

struct ViewSource {
  const std::uint8_t* code;       // padded grids, at the view's top-left cell
  const std::uint8_t* cover;
  const std::uint8_t* occupancy;
  int padded_width;
  int num_causes;
  int coverage_channel, edge_channel, teammate_channel;
  std::uint64_t misread_below;  // observation noise, 0 for none
  bool misread_always;
  bool noisy;
};

// One agent's view [C, V, V]. kView > 0 fixes V at compile time for the common radii, which lets
// the compiler unroll and vectorize the per-channel loops; 0 reads it from `v`.
template <int kView>
void write_view(const ViewSource& s, int v_runtime, bool self_active, std::uint8_t* vc,
                FastRng& noise_rng, float* o) {
  const int v = kView > 0 ? kView : v_runtime;
  const int vv = v * v, k = s.num_causes, pw = s.padded_width;
  for (int dy = 0; dy < v; ++dy) {
    for (int dx = 0; dx < v; ++dx) vc[dy * v + dx] = s.code[dy * pw + dx];
  }
  if (s.noisy) {
    for (int c = 0; c < vv; ++c) {
      const int shown = vc[c];
      if (shown > k || (!s.misread_always && noise_rng() >= s.misread_below)) continue;
      const int other = noise_rng.below(k);  // uniform over the K classes other than `shown`
      vc[c] = static_cast<std::uint8_t>(other < shown ? other : other + 1);
    }
  }
  for (int ch = 0; ch < k; ++ch) {
    const auto target = static_cast<std::uint8_t>(ch + 1);
    float* oc = o + ch * vv;
    for (int c = 0; c < vv; ++c) oc[c] = vc[c] == target ? 1.0f : 0.0f;
  }
  const auto outside = static_cast<std::uint8_t>(k + 1);
  float* edge = o + s.edge_channel * vv;
  for (int c = 0; c < vv; ++c) edge[c] = vc[c] == outside ? 1.0f : 0.0f;
  float* cov = o + s.coverage_channel * vv;
  float* team = o + s.teammate_channel * vv;
  for (int dy = 0; dy < v; ++dy) {
    for (int dx = 0; dx < v; ++dx) {
      cov[dy * v + dx] = s.cover[dy * pw + dx];
      team[dy * v + dx] = s.occupancy[dy * pw + dx];
    }
  }
  if (self_active) team[(v / 2) * v + v / 2] -= 1.0f;
}

}  // namespace

void WorldCore::write_observations() {
  const EnvConfig& cfg = sh->config;
  const ObservationLayout& l = sh->layout;
  const int n = cfg.num_agents, v = l.view;
  const int pw = sh->padded_width, w = map->width, h = map->height;
  const std::size_t os = static_cast<std::size_t>(l.observation_size());
  const float sx = w > 1 ? 1.0f / static_cast<float>(w - 1) : 0.0f;
  const float sy = h > 1 ? 1.0f / static_cast<float>(h - 1) : 0.0f;
  const float inv_com = 1.0f / static_cast<float>(cfg.r_com);
  const int com2 = cfg.r_com * cfg.r_com;
  std::uint8_t* const vc = view_codes.data();
  ViewSource src{nullptr,
                 nullptr,
                 nullptr,
                 pw,
                 l.num_causes,
                 l.coverage_channel,
                 l.edge_channel,
                 l.teammate_channel,
                 sh->misread_below,
                 sh->misread_always,
                 cfg.observation_noise > 0.0};

  for (int i = 0; i < n; ++i) {
    const Cell p = pos[i];
    const std::size_t base = static_cast<std::size_t>(p.y) * pw + p.x;  // view's top-left, padded
    float* const o = out.observations + i * os;
    src.code = &code[base];
    src.cover = &cover[base];
    src.occupancy = &occupancy[base];
    const bool self = active[i] != 0;
    switch (v) {
      case 9: write_view<9>(src, v, self, vc, noise_rng, o); break;
      case 7: write_view<7>(src, v, self, vc, noise_rng, o); break;
      case 5: write_view<5>(src, v, self, vc, noise_rng, o); break;
      case 3: write_view<3>(src, v, self, vc, noise_rng, o); break;
      default: write_view<0>(src, v, self, vc, noise_rng, o); break;
    }
    if (cfg.frontier_features) remember_view(p);

    float* f = out.features + i * l.features;
    f[0] = static_cast<float>(p.x) * sx;
    f[1] = static_cast<float>(p.y) * sy;
    f[2] = static_cast<float>(t) / static_cast<float>(cfg.t_max);
    float* mate = f + 3;
    for (int j = 0; j < n; ++j) {
      if (j == i) continue;
      const int dx = pos[j].x - p.x, dy = pos[j].y - p.y;
      if (active[j] && dx * dx + dy * dy <= com2) {
        mate[0] = 1.0f;
        mate[1] = static_cast<float>(dx) * inv_com;
        mate[2] = static_cast<float>(dy) * inv_com;
      } else {
        mate[0] = mate[1] = mate[2] = 0.0f;
      }
      mate += 3;
    }

    std::int64_t* next = out.next_cell_classes + i * kNumActions;
    for (int a = 0; a < kNumActions; ++a) next[a] = map->at(moved(p, a, w, h));
  }
  // After every view is remembered: the team shares one memory within the step.
  if (cfg.frontier_features) {
    for (int i = 0; i < n; ++i) {
      write_frontier(pos[i], out.features + (i + 1) * l.features - 3);
    }
  }
}

void WorldCore::remember_view(Cell p) {
  const int v = sh->layout.view, r = sh->config.r_obs, w = map->width, h = map->height;
  const std::uint8_t outside = static_cast<std::uint8_t>(sh->layout.num_causes + 1);
  for (int dy = 0; dy < v; ++dy) {
    const int y = p.y - r + dy;
    if (y < 0 || y >= h) continue;
    for (int dx = 0; dx < v; ++dx) {
      const int x = p.x - r + dx;
      const std::uint8_t shown = view_codes[static_cast<std::size_t>(dy) * v + dx];
      if (x >= 0 && x < w && shown != outside) seen[static_cast<std::size_t>(y) * w + x] = shown;
    }
  }
}

void WorldCore::write_frontier(Cell p, float* f) const {
  // Nearest (Manhattan, first in row-major order on ties) cell not yet credited that the team's
  // views never showed as a hazard: unseen, or last shown safe.
  const int w = map->width, h = map->height, r = sh->config.r_obs, pw = sh->padded_width;
  int best = -1, best_d = w + h;
  for (int y = 0; y < h; ++y) {
    const std::uint8_t* shown = &seen[static_cast<std::size_t>(y) * w];
    const std::uint8_t* credited = &cover[static_cast<std::size_t>(y + r) * pw + r];
    const int ay = std::abs(y - p.y);
    if (ay >= best_d) continue;
    for (int x = 0; x < w; ++x) {
      if (credited[x] || (shown[x] != 0 && shown[x] != kUnseen)) continue;
      const int d = ay + std::abs(x - p.x);
      if (d < best_d) {
        best_d = d;
        best = y * w + x;
      }
    }
  }
  if (best < 0) {
    f[0] = f[1] = f[2] = 0.0f;
    return;
  }
  f[0] = 1.0f;
  f[1] = w > 1 ? static_cast<float>(best % w - p.x) / static_cast<float>(w - 1) : 0.0f;
  f[2] = h > 1 ? static_cast<float>(best / w - p.y) / static_cast<float>(h - 1) : 0.0f;
}

void WorldCore::write_state_full() {
  const ObservationLayout& l = sh->layout;
  const int k = l.num_causes, w = map->width, h = map->height, hw = w * h;
  const int r = sh->config.r_obs, pw = sh->padded_width;
  float* grid = out.state_grid;
  std::fill_n(grid, static_cast<std::size_t>(l.state_grid_size()), 0.0f);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const int cell = y * w + x;
      const int cls = map->hazard[static_cast<std::size_t>(cell)];
      if (cls > 0) grid[(cls - 1) * hw + cell] = 1.0f;
      const std::size_t p = static_cast<std::size_t>(y + r) * pw + x + r;
      grid[k * hw + cell] = cover[p];
      grid[(k + 1) * hw + cell] = occupancy[p];
    }
  }
  write_state_features();
}

void WorldCore::write_state_features() {
  const EnvConfig& cfg = sh->config;
  const int w = map->width, h = map->height;
  float* f = out.state_features;
  f[0] = static_cast<float>(t) / static_cast<float>(cfg.t_max);
  f[1] = static_cast<float>(coverage());
  const float sx = w > 1 ? 1.0f / static_cast<float>(w - 1) : 0.0f;
  const float sy = h > 1 ? 1.0f / static_cast<float>(h - 1) : 0.0f;
  const float inv_delay = cfg.effects.delay_steps > 0 ? 1.0f / cfg.effects.delay_steps : 0.0f;
  const float inv_loss =
      cfg.effects.coverage_loss_steps > 0 ? 1.0f / cfg.effects.coverage_loss_steps : 0.0f;
  float* a = f + 2;
  for (int i = 0; i < cfg.num_agents; ++i, a += 6) {
    a[0] = static_cast<float>(pos[i].x) * sx;
    a[1] = static_cast<float>(pos[i].y) * sy;
    a[2] = active[i] ? 1.0f : 0.0f;
    a[3] = static_cast<float>(frozen[i]) * inv_delay;
    a[4] = static_cast<float>(loss[i]) * inv_loss;
    a[5] = damaged[i] ? 1.0f : 0.0f;
  }
}

}  // namespace internal
}  // namespace fmea::env
