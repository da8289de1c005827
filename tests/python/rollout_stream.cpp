// The C++ side of the Python determinism test (test_env.py): steps a VecEnv with actions read from
// a file and writes every output of every step as raw bytes, so that the Python binding, given the
// same config, seed and actions, must produce the same byte stream (the same hash).
//
//   rollout_stream CONFIG.json NUM_ENVS SEED ACTIONS.bin OUT.bin
//
// ACTIONS.bin holds int32 actions, NUM_ENVS x num_agents per step; the number of steps is its size
// over that. Per step (after step()), in this order: observations, features, next_cell_classes,
// rewards, costs, violations, alive, state_grid, state_features, done, terminated, truncated,
// final_observations, final_features, final_state_grid, final_state_features (the raw buffers),
// then each event as int32 episode, t, agent, cause, mode, effect and float64 confidence, then each
// finished episode as int64 episode, int32 length, float64 safe_coverage, j_risk, episode_return.
#include "fmea/env/config.hpp"
#include "fmea/env/vec_env.hpp"
#include "fmea/semantics/json_io.hpp"

#include <cstdint>
#include <cstdio>
#include <cstring>
#include <exception>
#include <fstream>
#include <iostream>
#include <span>
#include <string>
#include <vector>

namespace {

template <typename T>
void put(std::ofstream& out, const T& value) {
  out.write(reinterpret_cast<const char*>(&value), sizeof value);
}

template <typename T>
void put_span(std::ofstream& out, std::span<const T> s) {
  out.write(reinterpret_cast<const char*>(s.data()), static_cast<std::streamsize>(s.size_bytes()));
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 6) {
    std::cerr << "usage: rollout_stream CONFIG.json NUM_ENVS SEED ACTIONS.bin OUT.bin\n";
    return 2;
  }
  try {
    using namespace fmea::env;
    const EnvConfig config = load_env_config(argv[1]);
    const int num_envs = std::stoi(argv[2]);
    const std::uint64_t seed = std::stoull(argv[3]);
    const std::string text = fmea::semantics::read_file(argv[4]);
    VecEnv env(config, num_envs, seed);
    const std::size_t per_step = static_cast<std::size_t>(num_envs) * env.num_agents();
    if (text.size() % (per_step * sizeof(std::int32_t)) != 0) {
      std::cerr << "rollout_stream: " << argv[4] << " holds " << text.size()
                << " bytes, not a whole number of steps of " << per_step << " int32 actions\n";
      return 2;
    }
    const std::size_t steps = text.size() / (per_step * sizeof(std::int32_t));
    std::vector<int> actions(per_step);
    std::ofstream out(argv[5], std::ios::binary | std::ios::trunc);
    if (!out) {
      std::cerr << "rollout_stream: cannot write " << argv[5] << "\n";
      return 2;
    }
    for (std::size_t s = 0; s < steps; ++s) {
      std::memcpy(actions.data(), text.data() + s * per_step * sizeof(std::int32_t),
                  per_step * sizeof(std::int32_t));
      env.step(actions);
      put_span(out, env.observations());
      put_span(out, env.features());
      put_span(out, env.next_cell_classes());
      put_span(out, env.rewards());
      put_span(out, env.costs());
      put_span(out, env.violations());
      put_span(out, env.alive());
      put_span(out, env.state_grid());
      put_span(out, env.state_features());
      put_span(out, env.done());
      put_span(out, env.terminated());
      put_span(out, env.truncated());
      put_span(out, env.final_observations());
      put_span(out, env.final_features());
      put_span(out, env.final_state_grid());
      put_span(out, env.final_state_features());
      for (const auto& e : env.events()) {
        for (std::int32_t v : {e.episode, e.t, e.agent, e.cause, e.mode, e.effect}) put(out, v);
        put(out, e.confidence);
      }
      for (const auto& f : env.finished_episodes()) {
        put(out, static_cast<std::int64_t>(f.episode));
        put(out, static_cast<std::int32_t>(f.length));
        put(out, f.safe_coverage);
        put(out, f.j_risk);
        put(out, f.episode_return);
      }
    }
    std::cout << steps << " steps\n";
  } catch (const std::exception& e) {
    std::cerr << "rollout_stream: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
