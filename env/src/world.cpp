#include "fmea/env/world.hpp"

#include "world_core.hpp"

#include <stdexcept>
#include <string>

namespace fmea::env {

using internal::Shared;
using internal::WorldCore;

CoverageWorld::CoverageWorld(EnvConfig config)
    : core_(std::make_unique<WorldCore>(std::make_shared<const Shared>(std::move(config)), 0,
                                        nullptr)) {}
CoverageWorld::CoverageWorld(std::unique_ptr<WorldCore> core) : core_(std::move(core)) {}
CoverageWorld::CoverageWorld(CoverageWorld&&) noexcept = default;
CoverageWorld& CoverageWorld::operator=(CoverageWorld&&) noexcept = default;
CoverageWorld::~CoverageWorld() = default;

const WorldStep& CoverageWorld::reset(std::uint64_t seed) {
  return reset(seed, static_cast<int>(core_->episodes_started % core_->sh->maps->size()));
}

const WorldStep& CoverageWorld::reset(std::uint64_t seed, int map_index) {
  const int maps = core_->sh->maps->size();
  if (map_index < 0 || map_index >= maps) {
    throw std::invalid_argument("reset: map_index = " + std::to_string(map_index) +
                                ", expected 0.." + std::to_string(maps - 1));
  }
  core_->reset(seed, map_index, core_->episodes_started++);
  const int n = core_->sh->config.num_agents;
  std::fill_n(core_->out.rewards, n, 0.0f);
  std::fill_n(core_->out.costs, n, 0.0f);
  std::fill_n(core_->out.violations, n, 0.0f);
  return core_->result;
}

const WorldStep& CoverageWorld::step(std::span<const int> actions) {
  WorldCore& c = *core_;
  if (!c.started) throw std::logic_error("step() before reset()");
  if (c.done()) {
    throw std::logic_error("step() after the episode ended at t = " + std::to_string(c.t) +
                           (c.terminated ? " (terminated)" : " (truncated)") + "; call reset()");
  }
  const int n = c.sh->config.num_agents;
  if (static_cast<int>(actions.size()) != n) {
    throw std::invalid_argument("step: " + std::to_string(actions.size()) +
                                " actions, expected one per agent (" + std::to_string(n) + ")");
  }
  for (int i = 0; i < n; ++i) {
    if (actions[i] < 0 || actions[i] >= kNumActions) {
      throw std::invalid_argument("step: action of agent " + std::to_string(i) + " = " +
                                  std::to_string(actions[i]) + ", expected 0..4 (up, down, " +
                                  "left, right, stay)");
    }
  }
  c.step(actions.data());
  return c.result;
}

StateView CoverageWorld::state() const {
  if (!core_->started) throw std::logic_error("state() before reset()");
  const ObservationLayout& l = core_->sh->layout;
  return {{core_->out.state_grid, static_cast<std::size_t>(l.state_grid_size())},
          {core_->out.state_features, static_cast<std::size_t>(l.state_features)}};
}

const WorldStep& CoverageWorld::last() const {
  if (!core_->started) throw std::logic_error("last() before reset()");
  return core_->result;
}
const EnvConfig& CoverageWorld::config() const { return core_->sh->config; }
const ObservationLayout& CoverageWorld::layout() const { return core_->sh->layout; }
const MapSet& CoverageWorld::maps() const { return *core_->sh->maps; }
const Map& CoverageWorld::map() const {
  return core_->map ? *core_->map : (*core_->sh->maps)[0];
}
int CoverageWorld::map_index() const { return core_->map_index; }
int CoverageWorld::t() const { return core_->t; }
bool CoverageWorld::done() const { return core_->done(); }
std::span<const Cell> CoverageWorld::positions() const { return core_->pos; }
bool CoverageWorld::covered(Cell cell) const {
  if (!map().inside(cell)) return false;
  const int r = core_->sh->config.r_obs;
  return core_->cover[static_cast<std::size_t>(cell.y + r) * core_->sh->padded_width + cell.x +
                      r] != 0;
}
double CoverageWorld::safe_coverage() const { return core_->coverage(); }
const EpisodeStats& CoverageWorld::stats() const { return core_->stats; }
std::span<const double> CoverageWorld::class_risk_weights() const {
  return core_->sh->class_weight;
}

}  // namespace fmea::env
