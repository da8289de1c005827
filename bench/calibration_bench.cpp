// Calibration speed (bench/calibration_bench): loading an event log end to end, one offline solve
// of the paper preset after aggregation, one online bounded update on 256 new events, Ceres and
// NLopt side by side. Rates are Google Benchmark counters (events/s); run with
//   --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
// and read the medians. Targets (issue 4): loading >= 500k events/s, offline solve <= 5 ms,
// online update <= 1 ms.
#include "fmea/semantics/events.hpp"
#include "fmea/semantics/json_io.hpp"
#include "fmea/semantics/presets.hpp"
#include "fmea/solvers/calibrator.hpp"
#include "fmea/solvers/event_statistics.hpp"
#include "fmea/solvers/online_calibrator.hpp"

#include <benchmark/benchmark.h>

#include <cstdio>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

namespace {

using namespace fmea::semantics;
using namespace fmea::solvers;

const Tables& paper_true() {
  static const Tables t = tables_from_graph(load_preset("paper-true"));
  return t;
}
const Tables& paper_misspecified() {
  static const Tables t = tables_from_graph(load_preset("paper-misspecified"));
  return t;
}

// Cause beliefs with the true cause drawn from them (as the belief likelihood assumes).
std::vector<Event> with_beliefs(std::vector<Event> events, int num_causes, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (Event& e : events) {
    Vector b(num_causes);
    for (int c = 0; c < num_causes; ++c) b[c] = u(rng);
    b *= 0.3 / b.sum();
    b[e.cause] += 0.7;
    e.cause_belief = b / b.sum();
    e.cause = -1;
  }
  return events;
}

// A log file written once per process, removed at exit.
class LogFile {
 public:
  LogFile(const std::string& name, const std::vector<Event>& events)
      : path_((std::filesystem::temp_directory_path() /
               (name + "." + std::to_string(std::random_device{}()) + ".jsonl"))
                  .string()) {
    save_event_log(path_, paper_true().schema, events);
  }
  ~LogFile() { std::remove(path_.c_str()); }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

constexpr std::size_t kLogEvents = 200000;

void BM_LoadEventLog(benchmark::State& state) {
  const bool beliefs = state.range(0) != 0;
  static const LogFile known("calibration_bench_known",
                             simulate_events(paper_true(), kLogEvents, 1, DiagnosticModel{}));
  static const LogFile belief(
      "calibration_bench_beliefs",
      with_beliefs(simulate_events(paper_true(), kLogEvents, 1, DiagnosticModel{}), 6, 2));
  const std::string& path = beliefs ? belief.path() : known.path();
  std::size_t used = 0;
  for (auto _ : state) {
    const EventLog log = load_event_log(path, paper_true().schema);
    const EventStatistics stats = aggregate(log.events, paper_true().schema);
    used = stats.num_used();
    benchmark::DoNotOptimize(used);
  }
  state.SetLabel(beliefs ? "parse+validate+aggregate, cause beliefs"
                         : "parse+validate+aggregate, known causes");
  state.counters["events/s"] = benchmark::Counter(
      static_cast<double>(state.iterations() * kLogEvents), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_LoadEventLog)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

CalibrationOptions solver_options(int which) {
  CalibrationOptions o;
  o.backend = which == 0 ? CalibrationBackend::kCeres : CalibrationBackend::kNlopt;
  o.nlopt_algorithm = which == 2 ? NloptAlgorithm::kSlsqp : NloptAlgorithm::kLbfgs;
  return o;
}
const char* solver_name(int which) {
  return which == 0 ? "ceres" : which == 1 ? "nlopt-lbfgs" : "nlopt-slsqp";
}

// One offline solve of the paper preset from the mis-specified prior, on 20,000 aggregated events.
// Arg 1 selects the data: 0 known causes and modes (rows separate), 1 half the modes missing
// (rows coupled, one joint solve), 2 cause beliefs (coupled, joint solve), 3 cause beliefs solved
// by EM to convergence.
void BM_OfflineSolvePaper(benchmark::State& state) {
  const int which = static_cast<int>(state.range(0));
  const int data = static_cast<int>(state.range(1));
  DiagnosticModel d;
  if (data == 1) d.mode_observed = 0.5;
  std::vector<Event> events = simulate_events(paper_true(), 20000, 3, d);
  if (data >= 2) events = with_beliefs(std::move(events), 6, 4);
  CalibrationOptions o = solver_options(which);
  if (data == 3) o.coupled_solve = CoupledSolve::kEm;
  const EventStatistics stats = aggregate(events, paper_true().schema, o.gating);
  Calibrator calibrator(o);
  bool converged = true;
  for (auto _ : state) {
    const CalibrationReport r =
        calibrator.calibrate(paper_misspecified(), paper_misspecified(), stats);
    converged = converged && r.converged;
    benchmark::DoNotOptimize(r.objective.total);
  }
  if (!converged) state.SkipWithError("did not converge");
  state.SetLabel(std::string(solver_name(which)) +
                 (data == 0   ? ", known causes"
                  : data == 1 ? ", half the modes missing"
                  : data == 2 ? ", cause beliefs (20k distinct), joint"
                              : ", cause beliefs (20k distinct), EM"));
  state.counters["events/s"] = benchmark::Counter(
      static_cast<double>(state.iterations() * events.size()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_OfflineSolvePaper)
    ->ArgsProduct({{0, 1, 2}, {0}})
    ->ArgsProduct({{0, 1}, {1, 2, 3}})
    ->Unit(benchmark::kMillisecond);

// One online update: 256 new events into a full 50,000-event buffer, then one bounded,
// warm-started update (the call a training iteration makes). Arg 1: 1 for cause beliefs (every
// event its own belief, one EM step per update over the buffer's 50,000 patterns).
void BM_OnlineUpdate(benchmark::State& state) {
  const int which = static_cast<int>(state.range(0));
  const bool beliefs = state.range(1) != 0;
  OnlineCalibratorOptions o;
  const CalibrationOptions s = solver_options(which);
  o.calibration.backend = s.backend;
  o.calibration.nlopt_algorithm = s.nlopt_algorithm;
  OnlineCalibrator calibrator(paper_misspecified(), o);
  const std::size_t pool_size = 1 << 21;
  std::vector<Event> pool = simulate_events(paper_true(), beliefs ? pool_size / 8 : pool_size, 5,
                                            DiagnosticModel{});
  if (beliefs) pool = with_beliefs(std::move(pool), 6, 8);
  const std::size_t pool_used = pool.size();
  calibrator.add(std::vector<Event>(pool.begin(), pool.begin() + 50000));
  std::size_t next = 50000;
  std::vector<Event> batch(256);
  for (auto _ : state) {
    for (Event& e : batch) {
      e = pool[next];
      next = next + 1 == pool_used ? 0 : next + 1;
    }
    calibrator.add(batch);
    const CalibrationReport r = calibrator.update();
    benchmark::DoNotOptimize(r.tables.w_cm.data());
  }
  state.SetLabel(std::string(solver_name(which)) + ", buffer 50,000, 256 new events" +
                 (beliefs ? ", cause beliefs" : ""));
  state.counters["events/s"] = benchmark::Counter(static_cast<double>(state.iterations() * 256),
                                                  benchmark::Counter::kIsRate);
}
BENCHMARK(BM_OnlineUpdate)
    ->ArgsProduct({{0, 1, 2}, {0}})
    ->ArgsProduct({{0, 1}, {1}})
    ->Unit(benchmark::kMicrosecond);

// prefix followed by i; appending avoids a GCC 12 -Wrestrict false positive on "c" + to_string.
std::string numbered(const char* prefix, int i) {
  std::string s(prefix);
  s += std::to_string(i);
  return s;
}

// The 30x20x10 shape: one offline solve on 100,000 known-cause events (50 separate rows).
void BM_OfflineSolveRandom30x20x10(benchmark::State& state) {
  const int which = static_cast<int>(state.range(0));
  std::mt19937_64 rng(6);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  FmeaGraph g("random");
  std::vector<NodeRef> modes, effects;
  for (int m = 0; m < 20; ++m) modes.push_back(g.mode(numbered("m", m)));
  for (int e = 0; e < 10; ++e) effects.push_back(g.effect(numbered("e", e), u(rng)));
  for (int c = 0; c < 30; ++c) {
    NodeRef cause = g.cause(numbered("c", c));
    for (int m = 0; m < 20; ++m) {
      if (u(rng) < 0.5 || m == c % 20) cause.leads_to(modes[m], 0.1 + u(rng));
    }
  }
  for (int m = 0; m < 20; ++m) {
    for (int e = 0; e < 10; ++e) {
      if (u(rng) < 0.5 || e == m % 10) modes[m].leads_to(effects[e], 0.1 + u(rng));
    }
  }
  g.normalize_rows();
  const Tables truth = tables_from_graph(g);
  const Tables prior = uniform_tables(truth);
  const CalibrationOptions o = solver_options(which);
  const EventStatistics stats =
      aggregate(simulate_events(truth, 100000, 7, DiagnosticModel{}), truth.schema, o.gating);
  Calibrator calibrator(o);
  for (auto _ : state) {
    const CalibrationReport r = calibrator.calibrate(prior, prior, stats);
    benchmark::DoNotOptimize(r.objective.total);
  }
  state.SetLabel(std::string(solver_name(which)) + ", 50 rows");
  state.counters["events/s"] = benchmark::Counter(
      static_cast<double>(state.iterations() * 100000), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_OfflineSolveRandom30x20x10)->Arg(0)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
