// A guard for refactoring the trainer: the parameters after a few iterations of each kind of
// update (MAPPO with calibration, the GRU actor, MAPPO-Lagrangian, MACPO's trust-region step)
// are the ones recorded from the commit named below. Changes that are meant to keep the function
// of training (moving code between files, renaming, replacing method-name comparisons by
// switches) keep these hashes bit for bit; a change that means to alter training re-records them
// and says so in its commit.
//
// Bit-identical results hold for one build of LibTorch on one kind of CPU (oneDNN and OpenBLAS
// pick kernels by instruction set, and the summation order follows), so the test runs only on a
// CPU whose model name and vector instruction sets are those the hashes were recorded on, and is
// skipped, saying why, elsewhere. The model name alone is not enough: virtual machines report
// "AMD EPYC" for CPUs with different instruction sets (session 8 found a machine without
// AVX-512 where every hash differed, and 2901b7a's own trainer gave the same different hashes).
#include "fmea/policy/trainer.hpp"
#include "tiny_world.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

namespace fmea::policy {
namespace {

// Recorded with LibTorch 1.13.1 (Debian 1.13.1+dfsg-4, OpenBLAS 0.3.21 openmp) on an "AMD EPYC"
// with AVX2 and no AVX-512 (session 8): `at_2901b7a` by 2901b7a's own trainer (a program that
// runs these five cases, linked against a build of that commit), `now` by today's code. The
// first recording (session 4, another "AMD EPYC" whose instruction sets were not written down)
// is in this file's history.
constexpr const char* kRecordedCpu = "AMD EPYC; avx avx2 fma";

// The model name and which of the vector instruction sets that change kernels it has, as
// "model; flag flag ...".
std::string cpu_kind() {
  std::ifstream in("/proc/cpuinfo");
  std::string line, model, flags;
  while (std::getline(in, line)) {
    const auto colon = line.find(':');
    if (colon == std::string::npos) continue;
    const auto value = line.substr(std::min(line.size(), colon + 2));
    if (model.empty() && line.rfind("model name", 0) == 0) model = value;
    if (flags.empty() && line.rfind("flags", 0) == 0) flags = " " + value + " ";
  }
  std::string kind = model + ";";
  for (const char* f : {"avx", "avx2", "fma", "avx512f", "avx512bw", "avx512vl", "avx512_vnni",
                        "avx512_bf16", "amx_tile", "amx_bf16"}) {
    if (flags.find(std::string(" ") + f + " ") != std::string::npos) kind += std::string(" ") + f;
  }
  return kind;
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
      {"fmea-net", fmea_net, 3, 14915872922869075639ull, 10658546546385467014ull},
      {"gru", gru, 2, 80116056878124033ull, 16004527974321346737ull},
      {"mappo-lagrangian", lagrangian, 3, 11657023586136605563ull, 7154912712164880827ull},
      {"macpo", tiny_world("macpo"), 2, 10318814281121352430ull, 10834431425484448743ull},
      {"scalar-penalty", scalar, 2, 8162068829807183361ull, 14447734852376239945ull},
  };
}

class TrainerGolden : public ::testing::Test {
 protected:
  void SetUp() override {
    if (cpu_kind() != kRecordedCpu) {
      GTEST_SKIP() << "hashes recorded on '" << kRecordedCpu << "', this CPU is '" << cpu_kind()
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
