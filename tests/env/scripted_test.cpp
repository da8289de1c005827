#include "fmea/env/scripted.hpp"

#include <gtest/gtest.h>

namespace fmea::env {
namespace {

// The oracle knows the map: with no noise it reaches the coverage threshold without entering a
// hazard, on every density and on several map sizes.
TEST(GreedyCoverage, CoversToTheThresholdWithoutViolations) {
  for (double density : {kLowDensity, kMediumDensity, kHighDensity}) {
    for (int size : {10, 20, 30}) {
      EnvConfig c;
      c.width = c.height = size;
      c.density = density;
      c.num_maps = 3;
      CoverageWorld world(c);
      GreedyCoverage policy(c);
      std::vector<int> actions(c.num_agents);
      for (int episode = 0; episode < 3; ++episode) {
        world.reset(episode);
        while (!world.done()) {
          policy.act(world, actions);
          world.step(actions);
        }
        const EpisodeStats& s = world.stats();
        SCOPED_TRACE(::testing::Message() << size << "x" << size << " density " << density);
        EXPECT_TRUE(s.terminated);
        EXPECT_GE(s.safe_coverage, 0.90);
        EXPECT_EQ(s.violations, 0);
        EXPECT_EQ(s.j_risk, 0.0);
        // Five agents each credit at most one cell a step.
        EXPECT_GE(s.length * c.num_agents, s.covered_safe_cells - c.num_agents);
        EXPECT_LT(s.length, 2 * s.safe_cells);
      }
    }
  }
}

TEST(RandomPolicy, DrawsEveryActionUniformly) {
  RandomPolicy p(3);
  std::vector<int> a(50000);
  p.act(a);
  std::vector<double> count(5, 0);
  for (int x : a) {
    ASSERT_GE(x, 0);
    ASSERT_LT(x, 5);
    count[x] += 1;
  }
  const double sigma = std::sqrt(0.2 * 0.8 / 50000);
  for (double n : count) EXPECT_NEAR(n / 50000, 0.2, 5 * sigma);
}

}  // namespace
}  // namespace fmea::env
