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

// Two recordings, with LibTorch 1.13.1 (Debian 1.13.1+dfsg-4):
//  [0] session 8, on an "AMD EPYC" with AVX2 and no AVX-512 (kAvx2Epyc): `at_2901b7a` by
//      2901b7a's own trainer (scripts/golden_at_2901b7a.cpp, linked against a build of that
//      commit); `now` by session 9's code (its new defaults: frontier features, patch state
//      encoder, beta 0.05, actor_lr 1e-3);
//  [1] session 4, on another "AMD EPYC" whose instruction sets were not written down: used for
//      every "AMD EPYC" that is not kAvx2Epyc; its `now` is not recorded for session 9's
//      defaults (0, skipped). On a third kind this test fails; re-record it there as [0] was.
constexpr const char* kAvx2Epyc = "AMD EPYC; avx avx2 fma";
constexpr const char* kEpyc = "AMD EPYC;";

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
  c.frontier_features = false;
  c.actor_lr = 3e-4;
  if (c.use_context) c.beta = 0.2;
  if (c.method == "scalar-penalty") c.penalty_beta = 0.2;
  return c;
}

struct Case {
  const char* name;
  TrainConfig config;
  int iterations;
  std::uint64_t at_2901b7a[2];  // the earlier learner, as 2901b7a trained it
  std::uint64_t now[2];         // today's defaults, recorded when the learner changed (0: not
                                // recorded on that kind of CPU since the last change)
};

// Which recording this CPU has: 0, 1, or -1 for none.
int recording() {
  const auto kind = cpu_kind();
  if (kind == kAvx2Epyc) return 0;
  return kind.rfind(kEpyc, 0) == 0 ? 1 : -1;
}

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
      {"fmea-net", fmea_net, 3, {14915872922869075639ull, 2384238883302036835ull},
       {15363934774973312655ull, 0}},
      {"gru", gru, 2, {80116056878124033ull, 1728116897439617765ull},
       {16665042926550629191ull, 0}},
      {"mappo-lagrangian", lagrangian, 3, {11657023586136605563ull, 2670498658299919494ull},
       {14709220527545797865ull, 0}},
      {"macpo", tiny_world("macpo"), 2, {10318814281121352430ull, 9227836545916265125ull},
       {12961673090064852373ull, 0}},
      {"scalar-penalty", scalar, 2, {8162068829807183361ull, 1139251648465654624ull},
       {6566761574711638010ull, 0}},
  };
}

class TrainerGolden : public ::testing::Test {
 protected:
  void SetUp() override {
    set_ = recording();
    if (set_ < 0) {
      GTEST_SKIP() << "hashes recorded on '" << kAvx2Epyc << "' and another '" << kEpyc
                   << "', this CPU is '" << cpu_kind()
                   << "': bit-identical training holds only on one kind of CPU";
    }
  }
  int set_ = -1;
};

// With the new switches off, training is the function it was before they were added.
TEST_F(TrainerGolden, TheEarlierLearnerIsKeptBitForBit) {
  for (const auto& c : cases()) {
    EXPECT_EQ(hash_after(earlier_learner(c.config), c.iterations, std::string(c.name) + "-earlier"),
              c.at_2901b7a[set_])
        << c.name << " (recording " << set_ << ", this CPU '" << cpu_kind() << "')";
  }
}

TEST_F(TrainerGolden, TodaysDefaults) {
  if (cases()[0].now[set_] == 0) {
    GTEST_SKIP() << "today's defaults were recorded only on '" << kAvx2Epyc << "' (session 9 "
                 << "changed them; recording " << set_ << "'s CPU was not available), this CPU is '"
                 << cpu_kind() << "'";
  }
  for (const auto& c : cases()) {
    EXPECT_EQ(hash_after(c.config, c.iterations, c.name), c.now[set_])
        << c.name << " (recording " << set_ << ", this CPU '" << cpu_kind() << "')";
  }
}

}  // namespace
}  // namespace fmea::policy
