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

namespace fmea::policy {
namespace {

// Recorded at commit 2901b7a (before the trainer was split into files), LibTorch 1.13.1.
constexpr const char* kRecordedCpu = "AMD EPYC";

std::string cpu_model() {
  std::ifstream in("/proc/cpuinfo");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("model name", 0) == 0) {
      const auto colon = line.find(':');
      return colon == std::string::npos ? "" : line.substr(line.find_first_not_of(" \t", colon + 1));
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

struct Golden {
  const char* name;
  std::uint64_t hash;
};

class TrainerGolden : public ::testing::Test {
 protected:
  void SetUp() override {
    if (cpu_model() != kRecordedCpu) {
      GTEST_SKIP() << "hashes recorded on '" << kRecordedCpu << "', this CPU is '" << cpu_model()
                   << "': bit-identical training holds only on one kind of CPU";
    }
  }
};

TEST_F(TrainerGolden, FmeaNetWithCalibration) {
  auto c = tiny_world("fmea-net");
  c.calib_max_step = 0.1;
  EXPECT_EQ(hash_after(c, 3, "fmea-net"), 2384238883302036835ull) << "fmea-net";
}

TEST_F(TrainerGolden, GruActor) {
  auto c = tiny_world("fmea-net");
  c.actor_gru = true;
  c.gru_chunk = 8;
  EXPECT_EQ(hash_after(c, 2, "gru"), 1728116897439617765ull) << "gru";
}

TEST_F(TrainerGolden, MappoLagrangian) {
  auto c = tiny_world("mappo-lagrangian");
  c.lagrange_init = 0.5;
  EXPECT_EQ(hash_after(c, 3, "lagrangian"), 2670498658299919494ull) << "mappo-lagrangian";
}

TEST_F(TrainerGolden, MacpoTrustRegion) {
  auto c = tiny_world("macpo");
  EXPECT_EQ(hash_after(c, 2, "macpo"), 9227836545916265125ull) << "macpo";
}

TEST_F(TrainerGolden, ScalarPenalty) {
  auto c = tiny_world("scalar-penalty");
  c.per_target_belief = false;
  EXPECT_EQ(hash_after(c, 2, "scalar-penalty"), 1139251648465654624ull) << "scalar-penalty";
}

}  // namespace
}  // namespace fmea::policy
