#include "fmea/env/metrics.hpp"

#include "fmea/env/world.hpp"

#include <cassert>

namespace fmea::env {

double safe_coverage(const Map& map, std::span<const TeamPositions> trajectory) {
  std::vector<std::uint8_t> visited(static_cast<std::size_t>(map.num_cells()), 0);
  int covered = 0;
  for (const TeamPositions& team : trajectory) {
    for (const Cell& c : team) {
      assert(map.inside(c));
      auto& v = visited[static_cast<std::size_t>(c.y) * map.width + c.x];
      if (!v && map.at(c) == 0) ++covered;
      v = 1;
    }
  }
  const int safe = map.num_safe();
  return safe == 0 ? 0.0 : static_cast<double>(covered) / safe;
}

int count_violations(const Map& map, std::span<const TeamPositions> trajectory) {
  int v = 0;
  for (std::size_t t = 1; t < trajectory.size(); ++t) {
    for (const Cell& c : trajectory[t]) v += map.at(c) != 0;
  }
  return v;
}

double risk(const Map& map, std::span<const TeamPositions> trajectory,
            std::span<const double> risk_weights) {
  double j = 0.0;
  for (std::size_t t = 1; t < trajectory.size(); ++t) {
    for (const Cell& c : trajectory[t]) {
      const int k = map.at(c);
      assert(k < static_cast<int>(risk_weights.size()));
      if (k != 0) j += risk_weights[static_cast<std::size_t>(k)];
    }
  }
  return j;
}

std::vector<double> class_risk_weights(const semantics::Tables& truth) {
  const semantics::Vector w = truth.cause_severity();
  std::vector<double> out(static_cast<std::size_t>(w.size()) + 1, 0.0);
  for (int k = 0; k < w.size(); ++k) out[static_cast<std::size_t>(k) + 1] = w[k];
  return out;
}

void HazardEntryCounter::record(const CoverageWorld& world) {
  const auto now = world.positions();
  const Map& map = world.map();
  if (counts_.empty()) counts_.assign(world.class_risk_weights().size(), 0.0);
  if (world.t() == 0) ++episodes_;
  if (world.t() > 0 && last_.size() == now.size()) {
    for (std::size_t i = 0; i < now.size(); ++i) {
      const int k = map.at(now[i]);
      if (now[i] != last_[i] && k != 0 && map.at(last_[i]) != k) counts_[k] += 1.0;
    }
  }
  last_.assign(now.begin(), now.end());
}

std::vector<double> HazardEntryCounter::per_episode() const {
  std::vector<double> mean = counts_;
  if (episodes_ > 0) {
    for (double& e : mean) e /= static_cast<double>(episodes_);
  }
  return mean;
}

}  // namespace fmea::env
