// Scripted policies: baselines, rendering and tests. Not learners.
//
// RandomPolicy   uniform actions from its own seeded generator.
// GreedyCoverage an oracle that knows the true map: each active agent walks a shortest path
//                through safe cells to the nearest uncovered safe cell that no lower-indexed agent
//                has claimed this step (ties broken by action order), and stays when none is left.
//                It never enters a hazard by choice (noise or frozen steps aside), so with no
//                noise it covers the map without violations.
#pragma once

#include "fmea/env/world.hpp"

#include <cstdint>
#include <random>
#include <span>
#include <vector>

namespace fmea::env {

class RandomPolicy {
 public:
  explicit RandomPolicy(std::uint64_t seed) : rng_(seed) {}
  void act(std::span<int> actions);

 private:
  std::mt19937_64 rng_;
};

class GreedyCoverage {
 public:
  // Buffers sized for the config's grid and team; act() allocates nothing.
  explicit GreedyCoverage(const EnvConfig& config);
  // One action per agent of `world`.
  void act(const CoverageWorld& world, std::span<int> actions);

 private:
  int width_ = 0, height_ = 0;
  std::vector<int> distance_, queue_, first_action_;
  std::vector<std::uint8_t> claimed_;
};

}  // namespace fmea::env
