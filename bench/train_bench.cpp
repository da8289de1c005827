// Training throughput of the default setting (20x20, N = 5, medium density, fmea-net) on this
// machine, and the cost of its parts: batched inference for all agents of all worlds, and one
// forward + backward + Adam step of a minibatch. Counters are agent-steps/s or samples/s.
#include "fmea/policy/flat_adam.hpp"
#include "fmea/policy/networks.hpp"
#include "fmea/policy/trainer.hpp"
#include "fmea/semantics/json_io.hpp"
#include "fmea/semantics/tables.hpp"

#include <benchmark/benchmark.h>
#include <torch/torch.h>

#include <malloc.h>

namespace {

using namespace fmea::policy;

NetworkShape default_shape() {
  NetworkShape s;
  s.view_channels = 9;  // K + 3 for the paper's 6 causes
  s.view_size = 9;
  s.agent_features = 15;
  return s;
}

void BM_InferenceAllAgents(benchmark::State& state) {
  torch::set_num_threads(static_cast<int>(state.range(1)));
  ActorCritic net(default_shape());
  const int b = static_cast<int>(state.range(0));
  auto view = torch::rand({b, 9, 9, 9});
  auto agent = torch::rand({b, 15});
  auto alive = torch::ones({b});
  for (auto _ : state) {
    torch::InferenceMode guard;
    auto out = net->act(view, agent);
    auto v = net->value(out.features, alive, 5, {}, {});
    benchmark::DoNotOptimize(v.data_ptr<float>());
  }
  state.counters["samples/s"] = benchmark::Counter(
      static_cast<double>(state.iterations()) * b, benchmark::Counter::kIsRate);
}
BENCHMARK(BM_InferenceAllAgents)->Args({80, 1})->Args({80, 2})->Args({320, 2})->UseRealTime();

// The trainer's default network (TrainConfig: view centre, frontier features, the critic on the
// global state), built as the trainer builds it, as against the paper's (default_shape()).
NetworkShape trainer_shape() {
  const TrainConfig c;
  const auto prior = fmea::semantics::tables_from_graph(
      fmea::semantics::load_graph_or_preset(c.prior_graph));
  return network_shape(c, fmea::env::observation_layout(make_env_config(c)), prior);
}

// range(0) = samples (5 agents each), range(1) = threads, range(2) = 0 the paper's network,
// 1 the trainer's.
void BM_UpdateMinibatch(benchmark::State& state) {
  torch::set_num_threads(static_cast<int>(state.range(1)));
  const auto shape = state.range(2) == 1 ? trainer_shape() : default_shape();
  ActorCritic net(shape);
  torch::optim::Adam opt(net->parameters(), torch::optim::AdamOptions(3e-4));
  const int b = static_cast<int>(state.range(0));
  auto view = torch::rand({b, 9, 9, 9});
  auto agent = torch::rand({b, shape.agent_features});
  auto alive = torch::ones({b});
  auto actions = torch::randint(0, 5, {b}, torch::kInt64);
  torch::Tensor grid, features;
  if (shape.centralized_critic) {
    grid = torch::rand({b / 5, shape.state_channels, shape.state_height, shape.state_width});
    features = torch::rand({b / 5, shape.state_features});
  }
  for (auto _ : state) {
    auto out = net->act(view, agent);
    auto lp = torch::log_softmax(out.action_logits, -1).gather(1, actions.unsqueeze(1)).mean();
    auto v = net->value(out.features, alive, 5, grid, features).pow(2).mean();
    auto ce = out.cause_logits.logsumexp(-1).mean();
    opt.zero_grad();
    (v - lp + ce).backward();
    opt.step();
  }
  state.counters["samples/s"] = benchmark::Counter(
      static_cast<double>(state.iterations()) * b, benchmark::Counter::kIsRate);
}
BENCHMARK(BM_UpdateMinibatch)
    ->Args({1020, 1, 0})
    ->Args({1020, 2, 0})
    ->Args({1020, 1, 1})
    ->Args({1020, 2, 1})
    ->UseRealTime();

// The optimizer's part of one minibatch (zero the gradients, clip their joint norm to 0.5, one
// Adam step in two groups) for the default network, after a backward that left fresh gradients:
// range(0) = 0 torch::optim::Adam per parameter with clip_grad_norm_ (the trainer before
// FlatAdam), 1 FlatAdam (the trainer now).
void BM_OptimizerStep(benchmark::State& state) {
  torch::set_num_threads(2);
  ActorCritic net(default_shape());
  std::vector<torch::Tensor> actor, critic;
  for (const auto& p : net->named_parameters()) {
    (p.key().rfind("critic", 0) == 0 ? critic : actor).push_back(p.value());
  }
  const bool flat = state.range(0) == 1;
  std::vector<torch::optim::OptimizerParamGroup> groups;
  groups.emplace_back(actor, std::make_unique<torch::optim::AdamOptions>(3e-4));
  groups.emplace_back(critic, std::make_unique<torch::optim::AdamOptions>(1e-3));
  torch::optim::Adam per_parameter(std::move(groups));
  FlatAdam flat_adam({{actor, 3e-4}, {critic, 1e-3}});
  const auto params = net->parameters();
  std::vector<torch::Tensor> grads;
  for (const auto& p : params) grads.push_back(torch::randn_like(p));
  for (auto _ : state) {
    state.PauseTiming();
    for (std::size_t i = 0; i < params.size(); ++i) params[i].mutable_grad() = grads[i].clone();
    state.ResumeTiming();
    if (flat) {
      flat_adam.gather_gradients();
      flat_adam.clip_gathered_norm(0.5);
      flat_adam.step();
      flat_adam.zero_grad();
    } else {
      torch::nn::utils::clip_grad_norm_(params, 0.5);
      per_parameter.step();
      per_parameter.zero_grad();
    }
  }
}
BENCHMARK(BM_OptimizerStep)->Arg(0)->Arg(1)->UseRealTime()->Unit(benchmark::kMicrosecond);

// One whole iteration of the default trainer (16 worlds x 128 steps x 5 agents = 10,240
// agent-steps): collect, GAE, 5 epochs of minibatches, online calibration; range(0) = LibTorch
// threads, range(1) = the state encoder's form (0 strided, 1 patch; state_encoder).
void BM_TrainIteration(benchmark::State& state) {
  TrainConfig c;
  c.threads = static_cast<int>(state.range(0));
  c.state_encoder = state.range(1) == 1 ? "patch" : "strided";
  c.out = "/tmp/fmeanet-train-bench";
  Trainer trainer(c);
  trainer.iterate();  // warm-up: first allocation of the rollout tensors and Adam state
  double env = 0, inference = 0, update = 0, calibration = 0, steps = 0;
  for (auto _ : state) {
    const auto log = trainer.iterate();
    env += log.time_env;
    inference += log.time_inference;
    update += log.time_update;
    calibration += log.time_calibration;
    steps += static_cast<double>(c.num_envs) * c.rollout_steps * c.num_agents;
  }
  const double total = env + inference + update + calibration;
  state.counters["agent_steps/s"] = benchmark::Counter(steps, benchmark::Counter::kIsRate);
  state.counters["env_share"] = env / total;
  state.counters["inference_share"] = inference / total;
  state.counters["update_share"] = update / total;
  state.counters["calibration_share"] = calibration / total;
}
BENCHMARK(BM_TrainIteration)
    ->Args({1, 0})
    ->Args({2, 0})
    ->Args({1, 1})
    ->Args({2, 1})
    ->Iterations(3)
    ->Unit(benchmark::kSecond)
    ->UseRealTime();

}  // namespace

int main(int argc, char** argv) {
  mallopt(M_MMAP_THRESHOLD, 32 << 20);
  mallopt(M_TRIM_THRESHOLD, 512 << 20);
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
