// Batched forward propagation (cause belief -> mode belief, effect belief, risk) on the paper
// preset, reported as beliefs/s. Compare the precomputed Propagator with the one-shot forward().
// Also reading a large graph (issue 14: `graph validate` / `graph show` of a 100k-cause graph in
// under a second): parse + validate, and that plus the dense tables and the text `show` prints.
#include "fmea/semantics/inference.hpp"
#include "fmea/semantics/json_io.hpp"
#include "fmea/semantics/presets.hpp"

#include <benchmark/benchmark.h>

#include <random>
#include <string>
#include <vector>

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

// The graph JSON of `causes` causes (labelled), 5 modes, 4 effects, each cause linked to two
// modes: about 168 bytes per cause (16.8 MB for 100k).
std::string large_graph_text(int causes) {
  FmeaGraph g("large");
  std::vector<NodeRef> modes, effects;
  for (int m = 0; m < 5; ++m) modes.push_back(g.mode("m" + std::to_string(m)));
  for (int e = 0; e < 4; ++e) effects.push_back(g.effect("e" + std::to_string(e), 0.1 * (e + 1)));
  for (int m = 0; m < 5; ++m) modes[m].leads_to(effects[m % 4], 1.0);
  for (int c = 0; c < causes; ++c) {
    g.cause("c" + std::to_string(c), "Cause " + std::to_string(c))
        .leads_to(modes[c % 5], 0.6)
        .leads_to(modes[(c + 1) % 5], 0.4);
  }
  return graph_to_string(g);
}

void BM_ParseLargeGraph(benchmark::State& state) {
  const std::string text = large_graph_text(static_cast<int>(state.range(0)));
  for (auto _ : state) {
    FmeaGraph g = parse_graph(text, "large.json");
    benchmark::DoNotOptimize(g);
  }
  state.counters["causes"] = static_cast<double>(state.range(0));
}
BENCHMARK(BM_ParseLargeGraph)->Arg(10'000)->Arg(100'000)->Unit(benchmark::kMillisecond);

void BM_ShowLargeGraph(benchmark::State& state) {
  const std::string text = large_graph_text(static_cast<int>(state.range(0)));
  for (auto _ : state) {
    const Tables t = tables_from_graph(parse_graph(text, "large.json"));
    std::string out = format_tables(t) + format_ranking(t, fmea_ranking(t));
    benchmark::DoNotOptimize(out);
  }
  state.counters["causes"] = static_cast<double>(state.range(0));
}
BENCHMARK(BM_ShowLargeGraph)->Arg(100'000)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
