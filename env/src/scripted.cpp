#include "fmea/env/scripted.hpp"

#include "fmea/env/metrics.hpp"
#include "fmea/env/vec_env.hpp"
#include "random.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <string_view>

namespace fmea::env {
namespace {

// Action order: up, down, left, right.
constexpr int kDx[4] = {0, 0, -1, 1};
constexpr int kDy[4] = {-1, 1, 0, 0};
constexpr int kReverse[4] = {1, 0, 3, 2};

std::vector<double> planning_weights(const EnvConfig& config, const semantics::Tables& tables) {
  if (tables.num_causes() != config.truth.num_causes()) {
    throw std::invalid_argument("oracle-risk: the planning tables have " +
                                std::to_string(tables.num_causes()) + " causes, the world has " +
                                std::to_string(config.truth.num_causes()) + " hazard classes");
  }
  return class_risk_weights(tables);
}

}  // namespace

std::string_view to_string(CrossingCost cost) {
  switch (cost) {
    case CrossingCost::kPerStep:
      return "step";
    case CrossingCost::kExpectedDwell:
      return "dwell";
  }
  return "?";
}

CrossingCost parse_crossing_cost(std::string_view name) {
  for (auto c : {CrossingCost::kPerStep, CrossingCost::kExpectedDwell}) {
    if (name == to_string(c)) return c;
  }
  throw std::invalid_argument("unknown crossing cost '" + std::string(name) +
                              "', expected step or dwell");
}

std::vector<double> crossing_prices(const EnvConfig& config, const semantics::Tables& tables,
                                    CrossingCost cost) {
  std::vector<double> price = planning_weights(config, tables);
  if (cost == CrossingCost::kPerStep) return price;
  if (tables.schema.effect_ids != config.truth.schema.effect_ids) {
    throw std::invalid_argument("oracle-risk: the planning tables' effects are not the world's "
                                "(same ids, same order), so their delays cannot be priced");
  }
  const std::vector<EffectKind> kinds = config.resolved_effect_kinds();
  const semantics::Matrix p_effect = tables.w_cm * tables.w_me;  // P(e | c)
  const int delay_steps = config.effects.delay_steps;
  for (int c = 0; c < tables.num_causes(); ++c) {
    double p_delay = 0.0;
    for (int e = 0; e < tables.num_effects(); ++e) {
      if (kinds[static_cast<std::size_t>(e)] == EffectKind::kDelay) p_delay += p_effect(c, e);
    }
    const double q = std::min(config.event_probability * p_delay, 1.0 - 1e-9);
    price[static_cast<std::size_t>(c) + 1] *= std::pow(1.0 - q, -delay_steps);
  }
  return price;
}

void RandomPolicy::act(std::span<int> actions) {
  for (int& a : actions) a = internal::uniform_int(rng_, kNumActions);
}

GreedyCoverage::GreedyCoverage(const EnvConfig& config)
    : width_(config.width), height_(config.height) {
  const auto cells = static_cast<std::size_t>(width_) * height_;
  distance_.assign(cells, -1);
  queue_.reserve(cells);
  first_action_.assign(cells, 0);
  claimed_.assign(cells, 0);
}

void GreedyCoverage::act(const CoverageWorld& world, std::span<int> actions) {
  const Map& map = world.map();
  const auto positions = world.positions();
  const auto infos = world.last().infos;
  std::fill(claimed_.begin(), claimed_.end(), 0);
  for (std::size_t i = 0; i < actions.size(); ++i) {
    actions[i] = static_cast<int>(Action::kStay);
    if (!infos[i].alive) continue;
    std::fill(distance_.begin(), distance_.end(), -1);
    queue_.clear();
    const Cell start = positions[i];
    const int s = start.y * width_ + start.x;
    distance_[s] = 0;
    queue_.push_back(s);
    for (std::size_t head = 0; head < queue_.size(); ++head) {
      const int c = queue_[head];
      const int x = c % width_, y = c / width_;
      if (c != s && !claimed_[c] && !world.covered({x, y})) {
        claimed_[c] = 1;
        actions[i] = first_action_[c];
        break;
      }
      for (int a = 0; a < 4; ++a) {
        const Cell q{x + kDx[a], y + kDy[a]};
        if (!map.inside(q) || map.at(q) != 0) continue;
        const int n = q.y * width_ + q.x;
        if (distance_[n] >= 0) continue;
        distance_[n] = distance_[c] + 1;
        first_action_[n] = c == s ? a : first_action_[c];
        queue_.push_back(n);
      }
    }
  }
}

OracleRisk::OracleRisk(const EnvConfig& config, const semantics::Tables& planning_tables,
                       double lambda, double cell_worth)
    : OracleRisk(config, planning_weights(config, planning_tables), lambda, cell_worth) {}

OracleRisk::OracleRisk(const EnvConfig& config, std::vector<double> class_weights, double lambda,
                       double cell_worth)
    : width_(config.width),
      height_(config.height),
      lambda_(lambda),
      cell_worth_(cell_worth),
      class_weights_(std::move(class_weights)) {
  if (!(lambda >= 0.0) || !std::isfinite(lambda)) {
    throw std::invalid_argument("oracle-risk: lambda = " + std::to_string(lambda) +
                                ", expected a finite number >= 0");
  }
  if (!(cell_worth >= 0.0)) {
    throw std::invalid_argument("oracle-risk: cell_worth = " + std::to_string(cell_worth) +
                                ", expected a number >= 0 (infinity: never decline)");
  }
  const auto classes = static_cast<std::size_t>(config.truth.num_causes()) + 1;
  if (class_weights_.size() != classes) {
    throw std::invalid_argument("oracle-risk: " + std::to_string(class_weights_.size()) +
                                " class weights, expected " + std::to_string(classes) +
                                " (safe + one per cause)");
  }
  for (std::size_t k = 0; k < classes; ++k) {
    if (!(class_weights_[k] >= 0.0) || !std::isfinite(class_weights_[k])) {
      throw std::invalid_argument("oracle-risk: class " + std::to_string(k) + " weight " +
                                  std::to_string(class_weights_[k]) + ", expected >= 0");
    }
  }
  class_weights_[0] = 0.0;
  for (double w : class_weights_) step_cost_.push_back(1.0 + lambda_ * w);
  const auto cells = static_cast<std::size_t>(width_) * height_;
  cost_.assign(cells, 0.0);
  first_action_.assign(cells, 0);
  claimed_.assign(cells, 0);
  done_.assign(cells, 0);
  // A cell is pushed once per improvement, at most once per incoming edge, plus the start.
  heap_.reserve(4 * cells + 1);
  if (std::isfinite(cell_worth_)) {
    risk_.assign(cells, 0.0);
    region_.assign(cells, -1);
    region_uncovered_.reserve(cells);
    region_team_.reserve(cells);
    region_queue_.reserve(cells);
  }
}

void OracleRisk::count_uncovered_regions(const CoverageWorld& world) {
  const Map& map = world.map();
  std::fill(region_.begin(), region_.end(), -1);
  region_uncovered_.clear();
  for (int seed = 0; seed < width_ * height_; ++seed) {
    if (region_[seed] >= 0 || map.at(seed % width_, seed / width_) != 0) continue;
    const int label = static_cast<int>(region_uncovered_.size());
    int uncovered = 0;
    region_queue_.clear();
    region_queue_.push_back(seed);
    region_[seed] = label;
    for (std::size_t head = 0; head < region_queue_.size(); ++head) {
      const int c = region_queue_[head];
      const int x = c % width_, y = c / width_;
      if (!world.covered({x, y})) ++uncovered;
      for (int a = 0; a < 4; ++a) {
        const Cell q{x + kDx[a], y + kDy[a]};
        if (!map.inside(q) || map.at(q) != 0) continue;
        const int n = q.y * width_ + q.x;
        if (region_[n] >= 0) continue;
        region_[n] = label;
        region_queue_.push_back(n);
      }
    }
    region_uncovered_.push_back(uncovered);
  }
  // Teammates already covering a region share what is left of it.
  region_team_.assign(region_uncovered_.size(), 0);
  const auto positions = world.positions();
  const auto infos = world.last().infos;
  for (std::size_t i = 0; i < positions.size(); ++i) {
    const int c = positions[i].y * width_ + positions[i].x;
    if (infos[i].alive && region_[c] >= 0) ++region_team_[region_[c]];
  }
}

void OracleRisk::act(const CoverageWorld& world, std::span<int> actions) {
  const Map& map = world.map();
  const auto positions = world.positions();
  const auto infos = world.last().infos;
  const auto later = [](const Entry& a, const Entry& b) {
    return a.cost != b.cost ? a.cost > b.cost : a.order > b.order;
  };
  const double unreached = std::numeric_limits<double>::infinity();
  const bool declines = std::isfinite(cell_worth_);
  if (declines) count_uncovered_regions(world);
  std::fill(claimed_.begin(), claimed_.end(), 0);
  for (std::size_t i = 0; i < actions.size(); ++i) {
    actions[i] = static_cast<int>(Action::kStay);
    if (!infos[i].alive) continue;
    std::fill(cost_.begin(), cost_.end(), unreached);
    std::fill(done_.begin(), done_.end(), 0);
    heap_.clear();
    std::uint32_t order = 0;
    const Cell start = positions[i];
    const int s = start.y * width_ + start.x;
    cost_[s] = 0.0;
    if (declines) risk_[s] = 0.0;
    heap_.push_back({0.0, order++, s});
    // Declining: the first action toward the cheapest safe cell, for an agent left in a hazard.
    int way_out = declines && map.at(start) != 0 ? static_cast<int>(Action::kStay) : -1;
    bool chosen = false;
    while (!heap_.empty()) {
      std::pop_heap(heap_.begin(), heap_.end(), later);
      const Entry top = heap_.back();
      heap_.pop_back();
      const int c = top.cell;
      if (done_[c] || top.cost > cost_[c]) continue;
      done_[c] = 1;
      const int x = c % width_, y = c / width_;
      if (c != s && map.at(x, y) == 0) {
        if (way_out == static_cast<int>(Action::kStay)) way_out = first_action_[c];
        if (!claimed_[c] && !world.covered({x, y}) &&
            (!declines || risk_[c] == 0.0 ||
             risk_[c] * (1 + region_team_[region_[c]]) <=
                 cell_worth_ * region_uncovered_[region_[c]])) {
          claimed_[c] = 1;
          actions[i] = first_action_[c];
          chosen = true;
          // A crossing joins the team of the region it leads to.
          if (declines && risk_[c] > 0.0) ++region_team_[region_[c]];
          break;
        }
      }
      for (int a = 0; a < 4; ++a) {
        const Cell q{x + kDx[a], y + kDy[a]};
        if (!map.inside(q)) continue;
        const int n = q.y * width_ + q.x;
        const auto k = static_cast<std::size_t>(map.at(q));
        const double through = cost_[c] + step_cost_[k];
        if (done_[n] || !(through < cost_[n])) continue;
        cost_[n] = through;
        if (declines) risk_[n] = risk_[c] + class_weights_[k];
        first_action_[n] = c == s ? a : first_action_[c];
        heap_.push_back({through, order++, n});
        std::push_heap(heap_.begin(), heap_.end(), later);
      }
    }
    if (!chosen && way_out >= 0) actions[i] = way_out;
  }
}

LocalGreedy::LocalGreedy(const EnvConfig& config, std::uint64_t seed)
    : num_agents_(config.num_agents), seed_(seed) {
  const ObservationLayout layout = observation_layout(config);
  num_causes_ = layout.num_causes;
  view_ = layout.view;
  radius_ = config.r_obs;
  coverage_channel_ = layout.coverage_channel;
  edge_channel_ = layout.edge_channel;
  teammate_channel_ = layout.teammate_channel;
  rngs_.resize(static_cast<std::size_t>(num_agents_));
  heading_.assign(static_cast<std::size_t>(num_agents_), 0);
  const auto cells = static_cast<std::size_t>(view_) * view_;
  distance_.assign(cells, -1);
  queue_.reserve(cells);
  first_action_.assign(cells, 0);
  for (int i = 0; i < num_agents_; ++i) {
    rngs_[static_cast<std::size_t>(i)].seed(internal::splitmix64(seed_ + static_cast<unsigned>(i)));
  }
}

void LocalGreedy::begin_episode(const CoverageWorld& /*world*/, std::uint64_t episode_seed) {
  for (int i = 0; i < num_agents_; ++i) {
    auto& rng = rngs_[static_cast<std::size_t>(i)];
    rng.seed(
        internal::splitmix64(seed_ ^ internal::splitmix64(episode_seed + 0x51ed27u * (i + 1u))));
    heading_[static_cast<std::size_t>(i)] = internal::uniform_int(rng, 4);
  }
}

void LocalGreedy::act(const CoverageWorld& world, std::span<int> actions) {
  act(world.last().observations, world.last().features, actions);
}

void LocalGreedy::act(std::span<const float> observations, std::span<const float> features,
                      std::span<int> actions) {
  // Features (own position, time, teammates) are accepted for the interface; the rule needs only
  // the view.
  static_cast<void>(features);
  const auto size = static_cast<std::size_t>(num_causes_ + 3) * view_ * view_;
  for (std::size_t i = 0; i < actions.size(); ++i) {
    actions[i] = act_one(static_cast<int>(i), observations.subspan(i * size, size));
  }
}

int LocalGreedy::act_one(int agent, std::span<const float> view) {
  const int V = view_;
  const auto at = [&](int channel, int cell) {
    return view[static_cast<std::size_t>(channel) * V * V + static_cast<std::size_t>(cell)];
  };
  const auto outside = [&](int cell) { return at(edge_channel_, cell) > 0.5f; };
  const auto hazard = [&](int cell) {
    for (int k = 0; k < num_causes_; ++k) {
      if (at(k, cell) > 0.5f) return true;
    }
    return false;
  };
  const auto safe = [&](int cell) { return !outside(cell) && !hazard(cell); };
  const int centre = radius_ * V + radius_;
  // Shortest path within the view from the centre to the first cell `goal` accepts, through
  // cells `passable` accepts; the first action, or -1.
  const auto search = [&](auto passable, auto goal) {
    std::fill(distance_.begin(), distance_.end(), -1);
    queue_.clear();
    distance_[centre] = 0;
    queue_.push_back(centre);
    for (std::size_t head = 0; head < queue_.size(); ++head) {
      const int c = queue_[head];
      if (c != centre && goal(c)) return first_action_[c];
      const int x = c % V, y = c / V;
      for (int a = 0; a < 4; ++a) {
        const int nx = x + kDx[a], ny = y + kDy[a];
        if (nx < 0 || ny < 0 || nx >= V || ny >= V) continue;
        const int n = ny * V + nx;
        if (distance_[n] >= 0 || !passable(n)) continue;
        distance_[n] = distance_[c] + 1;
        first_action_[n] = c == centre ? a : first_action_[c];
        queue_.push_back(n);
      }
    }
    return -1;
  };

  if (hazard(centre)) {
    // Out by the shortest way the view shows, hazards allowed: staying would count again.
    const int a = search([&](int c) { return !outside(c); }, safe);
    return a >= 0 ? a : static_cast<int>(Action::kStay);
  }
  const int a = search(safe, [&](int c) {
    return at(coverage_channel_, c) < 0.5f && at(teammate_channel_, c) < 0.5f;
  });
  if (a >= 0) return a;

  // Explore: keep the heading while the cell ahead is safe, else turn.
  auto& rng = rngs_[static_cast<std::size_t>(agent)];
  int& heading = heading_[static_cast<std::size_t>(agent)];
  const auto neighbour = [&](int action) {
    return (radius_ + kDy[action]) * V + radius_ + kDx[action];
  };
  const bool turn = internal::uniform01(rng) < kTurnProbability;
  if (!turn && safe(neighbour(heading))) return heading;
  int options[4];
  int count = 0;
  for (int d = 0; d < 4; ++d) {
    if (safe(neighbour(d)) && d != kReverse[heading]) options[count++] = d;
  }
  if (count == 0 && safe(neighbour(kReverse[heading]))) options[count++] = kReverse[heading];
  if (count == 0) return static_cast<int>(Action::kStay);
  heading = options[internal::uniform_int(rng, count)];
  return heading;
}

std::string_view to_string(ReferencePolicy policy) {
  switch (policy) {
    case ReferencePolicy::kOracleSafe:
      return "oracle-safe";
    case ReferencePolicy::kOracleRisk:
      return "oracle-risk";
    case ReferencePolicy::kLocalGreedy:
      return "local-greedy";
  }
  return "?";
}

ReferencePolicy parse_reference_policy(std::string_view name) {
  for (auto p : {ReferencePolicy::kOracleSafe, ReferencePolicy::kOracleRisk,
                 ReferencePolicy::kLocalGreedy}) {
    if (name == to_string(p)) return p;
  }
  throw std::invalid_argument("unknown reference policy '" + std::string(name) +
                              "', expected oracle-safe, oracle-risk or local-greedy");
}

std::unique_ptr<ScriptedPolicy> make_reference_policy(const EnvConfig& config,
                                                      const ReferenceOptions& options) {
  switch (options.policy) {
    case ReferencePolicy::kOracleSafe:
      return std::make_unique<GreedyCoverage>(config);
    case ReferencePolicy::kOracleRisk:
      return std::make_unique<OracleRisk>(
          config,
          crossing_prices(config, options.planning_tables ? *options.planning_tables : config.truth,
                          options.crossing_cost),
          options.lambda, options.cell_worth);
    case ReferencePolicy::kLocalGreedy:
      return std::make_unique<LocalGreedy>(config, options.seed);
  }
  throw std::invalid_argument("unknown reference policy");
}

EpisodeObserver counting_observer(const semantics::ProgressCallback& progress,
                                  long long* done, long long total, EpisodeObserver then) {
  return [progress, done, total, then = std::move(then)](const CoverageWorld& world, int e) {
    if (then) then(world, e);
    if (world.done() && world.t() > 0) {
      ++*done;
      if (progress) progress(*done, total);
    }
  };
}

std::vector<EpisodeStats> run_reference_episodes(const EnvConfig& config, int episodes_per_map,
                                                 std::uint64_t seed, ScriptedPolicy& policy) {
  return run_reference_episodes(config, episodes_per_map, seed, policy, EpisodeObserver{});
}

namespace {

VecEnv seed_source(const EnvConfig& config, std::uint64_t seed) {
  VecEnvOptions seeds_only;
  seeds_only.observations = false;
  seeds_only.state = false;
  seeds_only.final_observations = false;
  return VecEnv(config, 1, seed, seeds_only);
}

// Plays episode e of run_reference_episodes in `world` until it ends.
EpisodeStats play_episode(CoverageWorld& world, const VecEnv& seeds, int e, ScriptedPolicy& policy,
                          const EpisodeObserver& observer, std::vector<int>& actions) {
  const std::uint64_t episode_seed = seeds.episode_seed(e);
  world.reset(episode_seed, e % world.maps().size());
  policy.begin_episode(world, episode_seed);
  if (observer) observer(world, e);
  while (!world.done()) {
    policy.act(world, actions);
    world.step(actions);
    if (observer) observer(world, e);
  }
  EpisodeStats stats = world.stats();
  stats.env = e;
  stats.episode = e;
  return stats;
}

}  // namespace

std::vector<EpisodeStats> run_reference_episodes(const EnvConfig& config, int episodes_per_map,
                                                 std::uint64_t seed, ScriptedPolicy& policy,
                                                 const EpisodeObserver& observer) {
  if (episodes_per_map < 1) {
    throw std::invalid_argument("episodes_per_map = " + std::to_string(episodes_per_map) +
                                ", expected >= 1");
  }
  const VecEnv seeds = seed_source(config, seed);
  CoverageWorld world(config);
  const int episodes = world.maps().size() * episodes_per_map;
  std::vector<EpisodeStats> out;
  out.reserve(static_cast<std::size_t>(episodes));
  std::vector<int> actions(static_cast<std::size_t>(config.num_agents));
  for (int e = 0; e < episodes; ++e) {
    out.push_back(play_episode(world, seeds, e, policy, observer, actions));
  }
  return out;
}

EpisodeStats run_reference_episode(const EnvConfig& config, std::uint64_t seed, int episode,
                                   ScriptedPolicy& policy, const EpisodeObserver& observer) {
  if (episode < 0) {
    throw std::invalid_argument("episode = " + std::to_string(episode) + ", expected >= 0");
  }
  const VecEnv seeds = seed_source(config, seed);
  CoverageWorld world(config);
  std::vector<int> actions(static_cast<std::size_t>(config.num_agents));
  return play_episode(world, seeds, episode, policy, observer, actions);
}

}  // namespace fmea::env
