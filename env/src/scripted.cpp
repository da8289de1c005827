#include "fmea/env/scripted.hpp"

#include "random.hpp"

#include <algorithm>

namespace fmea::env {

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
  static constexpr int kDx[4] = {0, 0, -1, 1};
  static constexpr int kDy[4] = {-1, 1, 0, 0};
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

}  // namespace fmea::env
