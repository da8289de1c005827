// Data-parallel training on this machine. Run one process per rank with RANK, WORLD_SIZE,
// MASTER_ADDR, MASTER_PORT set (none set: one process); bench/data_parallel.sh runs 1 and 2.
// Every rank runs the same benchmarks with fixed iteration counts, so the collectives stay in
// lockstep; rank 0 prints.
//   BM_TrainIteration      the default setting (20x20, N = 5, fmea-net) with 16 worlds in all,
//                          16 / W per rank, one LibTorch thread per process: agent_steps/s over
//                          all ranks, comm_s (time/comm) per iteration
//   BM_AllreduceGradients  the mean of the default network's gradients (one flat buffer), as
//                          the trainer does every minibatch: latency per call and MB/s
#include "fmea/policy/distributed.hpp"
#include "fmea/policy/networks.hpp"
#include "fmea/policy/trainer.hpp"

#include <benchmark/benchmark.h>
#include <torch/torch.h>

#include <malloc.h>

#include <cstdio>
#include <iostream>
#include <memory>

namespace {

using namespace fmea::policy;

std::shared_ptr<Communicator>& comm() {
  static std::shared_ptr<Communicator> c;
  return c;
}

void BM_TrainIteration(benchmark::State& state) {
  TrainConfig c;
  c.threads = 1;
  c.num_envs = 16 / comm()->size();
  c.out = "/tmp/fmeanet-data-parallel-bench";
  Trainer trainer(c, comm());
  trainer.iterate();  // warm-up: first allocation of the rollout tensors and Adam state
  double steps = 0, comm_s = 0, update = 0;
  for (auto _ : state) {
    const auto log = trainer.iterate();
    steps += static_cast<double>(c.num_envs) * comm()->size() * c.rollout_steps * c.num_agents;
    comm_s += log.time_comm;
    update += log.time_update;
  }
  const auto n = static_cast<double>(state.iterations());
  state.counters["agent_steps/s"] = benchmark::Counter(steps, benchmark::Counter::kIsRate);
  state.counters["comm_s"] = comm_s / n;
  state.counters["update_s"] = update / n;
  state.counters["processes"] = comm()->size();
}
BENCHMARK(BM_TrainIteration)->Iterations(4)->Unit(benchmark::kSecond)->UseRealTime();

void BM_AllreduceGradients(benchmark::State& state) {
  NetworkShape s;
  s.view_channels = 9;  // the default setting's 9x9x9 views and 15 features
  s.view_size = 9;
  s.agent_features = 15;
  ActorCritic net(s);
  std::vector<torch::Tensor> grads;
  std::int64_t numel = 0;
  for (const auto& p : net->parameters()) {
    grads.push_back(torch::rand_like(p));
    numel += p.numel();
  }
  for (auto _ : state) comm()->allreduce_mean(grads);
  state.counters["parameters"] = static_cast<double>(numel);
  state.counters["MB/s"] = benchmark::Counter(
      static_cast<double>(state.iterations()) * numel * 4 / 1e6, benchmark::Counter::kIsRate);
}
BENCHMARK(BM_AllreduceGradients)->Iterations(200)->Unit(benchmark::kMicrosecond)->UseRealTime();

}  // namespace

int main(int argc, char** argv) {
  mallopt(M_MMAP_THRESHOLD, 32 << 20);
  mallopt(M_TRIM_THRESHOLD, 512 << 20);
  comm() = connect(distributed_options_from_environment());
  if (comm()->rank() != 0) std::freopen("/dev/null", "w", stdout);
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  comm()->barrier();
  return 0;
}
