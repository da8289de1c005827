// Re-records TrainerGolden's `at_2901b7a` hashes (tests/policy/trainer_golden_test.cpp) on a new
// kind of CPU with 2901b7a's own trainer. Not part of this tree's build (it uses that commit's
// API). Session 8 ran it so:
//   git worktree add /work/base 2901b7a && cd /work/base
//   cat >> bench/CMakeLists.txt <<'X'
//   add_executable(golden_check /path/to/this/file.cpp)
//   target_include_directories(golden_check PRIVATE ${CMAKE_SOURCE_DIR}/tests/policy)
//   target_link_libraries(golden_check PRIVATE fmea_policy)
//   X
//   cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DFMEA_BUILD_PYTHON=OFF
//   cmake --build build --target golden_check && build/bench/golden_check
// The cases and their settings must stay those of cases() and hash_after() in the test.
#include "fmea/policy/trainer.hpp"
#include "tiny_world.hpp"
#include <filesystem>
#include <iostream>
using namespace fmea::policy;
std::uint64_t run(TrainConfig c, int iterations, const std::string& name) {
  c.seed = 11; c.num_envs = 4; c.hidden = 32; c.epochs = 2;
  c.out = "/tmp/golden-base-" + name;
  std::filesystem::remove_all(c.out);
  Trainer t(c);
  for (int i = 0; i < iterations; ++i) t.iterate();
  return t.parameter_hash();
}
int main() {
  auto fmea_net = tiny_world("fmea-net");
  fmea_net.calib_max_step = 0.1;
  auto gru = tiny_world("fmea-net");
  gru.actor_gru = true;
  gru.gru_chunk = 8;
  auto lagrangian = tiny_world("mappo-lagrangian");
  lagrangian.lagrange_init = 0.5;
  auto scalar = tiny_world("scalar-penalty");
  scalar.per_target_belief = false;
  scalar.penalty_beta = 0.2;
  std::cout << "fmea-net " << run(fmea_net, 3, "f") << "\n";
  std::cout << "gru " << run(gru, 2, "g") << "\n";
  std::cout << "mappo-lagrangian " << run(lagrangian, 3, "l") << "\n";
  std::cout << "macpo " << run(tiny_world("macpo"), 2, "m") << "\n";
  std::cout << "scalar-penalty " << run(scalar, 2, "s") << "\n";
}
