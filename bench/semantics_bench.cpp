// Batched forward propagation (cause belief -> mode belief, effect belief, risk) on the paper
// preset, reported as beliefs/s. Compare the precomputed Propagator with the one-shot forward().
#include "fmea/semantics/inference.hpp"
#include "fmea/semantics/presets.hpp"

#include <benchmark/benchmark.h>

#include <random>

namespace {

using namespace fmea::semantics;

Matrix random_beliefs(int batch, int causes, unsigned seed) {
  std::mt19937 rng(seed);
  std::gamma_distribution<double> g(1.0, 1.0);
  Matrix b(batch, causes);
  for (int i = 0; i < batch; ++i) {
    for (int c = 0; c < causes; ++c) b(i, c) = g(rng);
    b.row(i) /= b.row(i).sum();
  }
  return b;
}

void BM_PropagatorPaperPreset(benchmark::State& state) {
  const Tables t = tables_from_graph(load_preset("paper-true"));
  const Propagator prop(t);
  const Matrix b = random_beliefs(static_cast<int>(state.range(0)), t.num_causes(), 1);
  Beliefs out;
  prop.propagate(b, &out);
  for (auto _ : state) {
    prop.propagate(b, &out);
    benchmark::DoNotOptimize(out.risk.data());
    benchmark::ClobberMemory();
  }
  state.counters["beliefs/s"] =
      benchmark::Counter(static_cast<double>(state.iterations() * state.range(0)),
                         benchmark::Counter::kIsRate);
}
BENCHMARK(BM_PropagatorPaperPreset)->Arg(256)->Arg(4096)->Arg(65536);

void BM_ForwardPaperPreset(benchmark::State& state) {
  const Tables t = tables_from_graph(load_preset("paper-true"));
  const Matrix b = random_beliefs(static_cast<int>(state.range(0)), t.num_causes(), 1);
  for (auto _ : state) {
    Beliefs out = forward(t, b);
    benchmark::DoNotOptimize(out.risk.data());
  }
  state.counters["beliefs/s"] =
      benchmark::Counter(static_cast<double>(state.iterations() * state.range(0)),
                         benchmark::Counter::kIsRate);
}
BENCHMARK(BM_ForwardPaperPreset)->Arg(256)->Arg(4096)->Arg(65536);

void BM_RiskOnly(benchmark::State& state) {
  const Tables t = tables_from_graph(load_preset("paper-true"));
  const Propagator prop(t);
  const Matrix b = random_beliefs(static_cast<int>(state.range(0)), t.num_causes(), 1);
  Vector risk;
  prop.risk(b, &risk);
  for (auto _ : state) {
    prop.risk(b, &risk);
    benchmark::DoNotOptimize(risk.data());
  }
  state.counters["beliefs/s"] =
      benchmark::Counter(static_cast<double>(state.iterations() * state.range(0)),
                         benchmark::Counter::kIsRate);
}
BENCHMARK(BM_RiskOnly)->Arg(4096);

}  // namespace

BENCHMARK_MAIN();
