// A guard for refactoring the trainer: the parameters after a few iterations of each kind of
// update (MAPPO with calibration, the GRU actor, MAPPO-Lagrangian, MACPO's trust-region step)
// are the ones recorded from the commit named below. Changes that are meant to keep the function
// of training (moving code between files, renaming, replacing method-name comparisons by
// switches) keep these hashes bit for bit; a change that means to alter training re-records them
// and says so in its commit.
//
// Bit-identical results hold for one build of LibTorch on one kind of CPU (oneDNN picks kernels
// by instruction set, and the summation order follows), so the test runs only on the CPU model
// the hashes were recorded on and is skipped, saying why, elsewhere.
#include "fmea/policy/trainer.hpp"
#include "tiny_world.hpp"

#include <gtest/gtest.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

namespace fmea::policy {
namespace {

// Recorded with LibTorch 1.13.1: `at_2901b7a` at that commit (before the trainer was split into
// files), `now` when the learner changed (view centre, centralized critic with the strided state
// encoder, normalized reward, even minibatches).
constexpr const char* kRecordedCpu = "AMD EPYC";

std::string cpu_model() {
  std::ifstream in("/proc/cpuinfo");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("model name", 0) == 0) {
      const auto colon = line.find(':');
      if (colon == std::string::npos) return "";
      return line.substr(line.find_first_not_of(" \t", colon + 1));
    }
  }
  return "";
}

std::uint64_t hash_after(TrainConfig config, int iterations, const std::string& name) {
  config.seed = 11;
  config.num_envs = 4;
  config.hidden = 32;
  config.epochs = 2;
  config.out = ::testing::TempDir() + "/fmeanet-golden-" + name;
  std::filesystem::remove_all(config.out);
  Trainer trainer(config);
  for (int i = 0; i < iterations; ++i) trainer.iterate();
  return trainer.parameter_hash();
}

// The learner as it was at 2901b7a: the switches added since turned off (the even minibatch
// schedule cuts the tiny world's rollouts into the same batches as the earlier cut).
TrainConfig earlier_learner(TrainConfig c) {
  c.view_centre = false;
  c.centralized_critic = false;
  c.normalize_reward = false;
  if (c.method == "scalar-penalty") c.penalty_beta = 0.2;
  return c;
}

struct Case {
  const char* name;
  TrainConfig config;
  int iterations;
  std::uint64_t at_2901b7a;  // the earlier learner, recorded before the trainer was split
  std::uint64_t now;         // today's defaults, recorded when the learner changed
};

std::vector<Case> cases() {
  auto fmea_net = tiny_world("fmea-net");
  fmea_net.calib_max_step = 0.1;
  auto gru = tiny_world("fmea-net");
  gru.actor_gru = true;
  gru.gru_chunk = 8;
  auto lagrangian = tiny_world("mappo-lagrangian");
  lagrangian.lagrange_init = 0.5;
  auto scalar = tiny_world("scalar-penalty");
  scalar.per_target_belief = false;
  return {
      {"fmea-net", fmea_net, 3, 2384238883302036835ull, 13782675570163845010ull},
      {"gru", gru, 2, 1728116897439617765ull, 2508179502004587681ull},
      {"mappo-lagrangian", lagrangian, 3, 2670498658299919494ull, 6291042980648960966ull},
      {"macpo", tiny_world("macpo"), 2, 9227836545916265125ull, 1453199169672517502ull},
      {"scalar-penalty", scalar, 2, 1139251648465654624ull, 5706201326208916095ull},
  };
}

class TrainerGolden : public ::testing::Test {
 protected:
  void SetUp() override {
    if (cpu_model() != kRecordedCpu) {
      GTEST_SKIP() << "hashes recorded on '" << kRecordedCpu << "', this CPU is '" << cpu_model()
                   << "': bit-identical training holds only on one kind of CPU";
    }
  }
};

// With the new switches off, training is the function it was before they were added.
TEST_F(TrainerGolden, TheEarlierLearnerIsKeptBitForBit) {
  for (const auto& c : cases()) {
    EXPECT_EQ(hash_after(earlier_learner(c.config), c.iterations, std::string(c.name) + "-earlier"),
              c.at_2901b7a)
        << c.name;
  }
}

TEST_F(TrainerGolden, TodaysDefaults) {
  for (const auto& c : cases()) {
    EXPECT_EQ(hash_after(c.config, c.iterations, c.name), c.now) << c.name;
  }
}

}  // namespace
}  // namespace fmea::policy
