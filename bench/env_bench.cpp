// Throughput of the coverage world: agent-steps per second with random actions.
//
//   VecEnvStep/full         20x20, N=5, B=64, medium density, default options: observations
//                           [B*N, 9, 9, 9], features, next-cell labels, centralized state
//   VecEnvStep/noisy        the same with observation and actuation noise 0.1 (SN suite)
//   VecEnvStep/dynamics     dynamics only (no observations, no state)
//   .../*_no_abort          the same with abort_removes_agent = false: every agent stays active
//   WorldStep               one CoverageWorld, N=5, through the PettingZoo-style step()
//   GenerateMap             one 20x20 medium map
//
// Actions come from an inline xorshift generator inside the timed loop (about 1 ns per action).
// Targets on one core: >= 2M agent-steps/s with observations, >= 20M dynamics only.
// Run: env_bench --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include "fmea/env/vec_env.hpp"

#include <benchmark/benchmark.h>

#include <cstdint>
#include <vector>

namespace {

using namespace fmea::env;

struct FastActions {
  std::uint64_t state = 0x9e3779b97f4a7c15ULL;
  void fill(std::vector<int>& actions) {
    for (int& a : actions) {
      state ^= state << 13;
      state ^= state >> 7;
      state ^= state << 17;
      a = static_cast<int>(((state >> 32) * kNumActions) >> 32);
    }
  }
};

void vec_env_step(benchmark::State& state, VecEnvOptions options, double noise,
                  bool aborts = true) {
  EnvConfig config;
  config.observation_noise = noise;
  config.actuation_noise = noise;
  config.effects.abort_removes_agent = aborts;
  const int num_envs = 64;
  VecEnv env(config, num_envs, 1, options);
  std::vector<int> actions(static_cast<std::size_t>(num_envs) * config.num_agents);
  FastActions gen;
  std::int64_t episodes = 0;
  for (auto _ : state) {
    gen.fill(actions);
    env.step(actions);
    episodes += static_cast<std::int64_t>(env.finished_episodes().size());
    benchmark::DoNotOptimize(env.rewards().data());
    benchmark::DoNotOptimize(env.observations().data());
    benchmark::ClobberMemory();
  }
  const double agent_steps = static_cast<double>(state.iterations()) * num_envs * config.num_agents;
  state.counters["agent_steps/s"] = benchmark::Counter(agent_steps, benchmark::Counter::kIsRate);
  state.counters["episodes"] = static_cast<double>(episodes);
}

void BM_VecEnvStep_Full(benchmark::State& state) { vec_env_step(state, VecEnvOptions{}, 0.0); }
void BM_VecEnvStep_Noisy(benchmark::State& state) { vec_env_step(state, VecEnvOptions{}, 0.1); }
void BM_VecEnvStep_Dynamics(benchmark::State& state) {
  vec_env_step(state, VecEnvOptions{false, false, false}, 0.0);
}
// Random agents abort within a few hundred steps and aborted agents cost little; without aborts
// every agent stays active, the conservative rate.
void BM_VecEnvStep_FullNoAbort(benchmark::State& state) {
  vec_env_step(state, VecEnvOptions{}, 0.0, false);
}
void BM_VecEnvStep_DynamicsNoAbort(benchmark::State& state) {
  vec_env_step(state, VecEnvOptions{false, false, false}, 0.0, false);
}

void BM_WorldStep(benchmark::State& state) {
  EnvConfig config;
  CoverageWorld world(config);
  world.reset(1);
  std::vector<int> actions(static_cast<std::size_t>(config.num_agents));
  FastActions gen;
  std::uint64_t seed = 1;
  for (auto _ : state) {
    gen.fill(actions);
    const WorldStep& s = world.step(actions);
    benchmark::DoNotOptimize(s.rewards.data());
    if (s.terminated || s.truncated) world.reset(++seed);
  }
  state.counters["agent_steps/s"] = benchmark::Counter(
      static_cast<double>(state.iterations()) * config.num_agents, benchmark::Counter::kIsRate);
}

void BM_GenerateMap(benchmark::State& state) {
  MapSpec spec;
  std::uint64_t seed = 0;
  for (auto _ : state) {
    Map m = generate_map(spec, ++seed);
    benchmark::DoNotOptimize(m.hazard.data());
  }
  state.counters["maps/s"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}

BENCHMARK(BM_VecEnvStep_Full)->Name("VecEnvStep/full")->MinTime(1.0);
BENCHMARK(BM_VecEnvStep_Noisy)->Name("VecEnvStep/noisy")->MinTime(1.0);
BENCHMARK(BM_VecEnvStep_Dynamics)->Name("VecEnvStep/dynamics")->MinTime(1.0);
BENCHMARK(BM_VecEnvStep_FullNoAbort)->Name("VecEnvStep/full_no_abort")->MinTime(1.0);
BENCHMARK(BM_VecEnvStep_DynamicsNoAbort)->Name("VecEnvStep/dynamics_no_abort")->MinTime(1.0);
BENCHMARK(BM_WorldStep)->Name("WorldStep")->MinTime(0.5);
BENCHMARK(BM_GenerateMap)->Name("GenerateMap")->MinTime(0.5);

}  // namespace

int main(int argc, char** argv) {
  benchmark::AddCustomContext("world", "20x20, N=5, medium density, r_obs=4, paper-true");
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
