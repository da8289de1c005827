// Shapes, tables and event generators shared by the solvers tests. Every behaviour is tested over
// a dense 2x2x2 graph, the paper's 6x5x4 preset and a random 30x20x10 graph with structural zeros.
#pragma once

#include "fmea/semantics/corruption.hpp"
#include "fmea/semantics/events.hpp"
#include "fmea/semantics/graph.hpp"
#include "fmea/semantics/presets.hpp"
#include "fmea/semantics/tables.hpp"
#include "fmea/solvers/calibration_options.hpp"
#include "fmea/solvers/event_statistics.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <string>
#include <vector>

namespace fmea::solvers::testing {

using semantics::Event;
using semantics::Matrix;
using semantics::Tables;
using semantics::Vector;

inline std::string numbered(const char* prefix, int i) {
  std::string s(prefix);
  s += std::to_string(i);
  return s;
}

// A random row over n columns, each supported with probability `density` (at least `min_support`
// supported), entries >= 0.1 / n before normalization so optima stay interior.
inline std::vector<double> random_row(int n, double density, int min_support,
                                      std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<int> order(n);
  for (int i = 0; i < n; ++i) order[i] = i;
  std::shuffle(order.begin(), order.end(), rng);
  std::vector<double> row(n, 0.0);
  for (int i = 0; i < n; ++i) {
    if (i < min_support || u(rng) < density) row[order[i]] = 0.1 + u(rng);
  }
  double sum = 0.0;
  for (double x : row) sum += x;
  for (double& x : row) x /= sum;
  return row;
}

// A random validated graph's tables; rows have at least two links except every fifth row of w_cm
// (causes 4, 9, ...), which has one, so fixed rows are exercised too.
inline Tables random_tables(int num_causes, int num_modes, int num_effects, std::uint64_t seed,
                            double density = 0.5) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  semantics::FmeaGraph g(numbered("random_", num_causes));
  std::vector<semantics::NodeRef> causes, modes, effects;
  for (int c = 0; c < num_causes; ++c) causes.push_back(g.cause(numbered("c", c)));
  for (int m = 0; m < num_modes; ++m) modes.push_back(g.mode(numbered("m", m)));
  for (int e = 0; e < num_effects; ++e) effects.push_back(g.effect(numbered("e", e), u(rng)));
  for (int c = 0; c < num_causes; ++c) {
    const bool single = num_modes > 1 && c % 5 == 4;
    const auto row = single ? random_row(num_modes, 0.0, 1, rng)
                            : random_row(num_modes, density, std::min(2, num_modes), rng);
    for (int m = 0; m < num_modes; ++m) {
      if (row[m] > 0.0) causes[c].leads_to(modes[m], row[m]);
    }
  }
  for (int m = 0; m < num_modes; ++m) {
    const auto row = random_row(num_effects, density, std::min(2, num_effects), rng);
    for (int e = 0; e < num_effects; ++e) {
      if (row[e] > 0.0) modes[m].leads_to(effects[e], row[e]);
    }
  }
  g.normalize_rows();
  return semantics::tables_from_graph(g);
}

inline Tables paper_true() { return semantics::tables_from_graph(semantics::load_preset("paper-true")); }
inline Tables paper_misspecified() {
  return semantics::tables_from_graph(semantics::load_preset("paper-misspecified"));
}

// A world and a wrong prior of the same shape and support.
struct Scenario {
  std::string name;
  Tables truth;
  Tables prior;
};

inline Scenario make_scenario(const std::string& name) {
  if (name == "paper_6x5x4") return {name, paper_true(), paper_misspecified()};
  Tables truth = name == "dense_2x2x2" ? random_tables(2, 2, 2, 7, 1.0)
                                       : random_tables(30, 20, 10, 11, 0.5);
  semantics::CorruptionOptions o;
  o.seed = 3;
  o.flip_rows = name == "dense_2x2x2" ? 2 : 8;
  Tables prior = semantics::corrupt(truth, semantics::CorruptionKind::kLinkFlip, o).tables;
  return {name, truth, prior};
}

inline std::vector<std::string> scenario_names() {
  return {"dense_2x2x2", "paper_6x5x4", "random_30x20x10"};
}

// A perfect diagnostic: every report right, confidence 1.
inline semantics::DiagnosticModel exact_diagnostic() {
  semantics::DiagnosticModel d;
  d.mode_accuracy = d.effect_accuracy = 1.0;
  d.correct_confidence_low = 1.0;
  return d;
}

// Events whose cause is drawn from a random belief b (sharpness: weight of a random favourite
// cause, the rest spread at random), reported with that belief: the belief likelihood is then
// the true one. With palette > 0 the beliefs are drawn from that many fixed ones (so that equal
// beliefs repeat), else every event has its own.
inline std::vector<Event> belief_events(const Tables& truth, std::size_t n, std::uint64_t seed,
                                        double sharpness,
                                        const semantics::DiagnosticModel& diagnostic,
                                        int palette = 0) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const int nc = truth.num_causes();
  auto draw_belief = [&] {
    Vector b(nc);
    for (int c = 0; c < nc; ++c) b[c] = u(rng);
    b *= (1.0 - sharpness) / b.sum();
    b[std::uniform_int_distribution<int>(0, nc - 1)(rng)] += sharpness;
    return b;
  };
  std::vector<Vector> fixed;
  for (int k = 0; k < palette; ++k) fixed.push_back(draw_belief());
  std::vector<Event> events;
  events.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    const Vector b = palette > 0 ? fixed[rng() % static_cast<std::uint64_t>(palette)] : draw_belief();
    std::discrete_distribution<int> pick(b.data(), b.data() + nc);
    auto sample = semantics::sample_failure(truth, pick(rng), diagnostic, rng);
    sample.event.cause = -1;
    sample.event.cause_belief = b / b.sum();
    events.push_back(sample.event);
  }
  return events;
}

// Largest |a - b| over all entries of both tables.
inline double max_abs_difference(const Tables& a, const Tables& b) {
  return std::max((a.w_cm - b.w_cm).cwiseAbs().maxCoeff(), (a.w_me - b.w_me).cwiseAbs().maxCoeff());
}

// Counts of one-hot events for the closed form: n_cm[c, m] and n_me[m, e] of events with cause,
// mode (and effect) reported.
struct Counts {
  Matrix cm, me;
};
inline Counts count_events(const Tables& t, const std::vector<Event>& events, double tau = 0.0) {
  Counts k{Matrix::Zero(t.num_causes(), t.num_modes()), Matrix::Zero(t.num_modes(), t.num_effects())};
  for (const Event& e : events) {
    if (e.confidence < tau || e.cause < 0 || e.mode < 0) continue;
    k.cm(e.cause, e.mode) += 1.0;
    if (e.effect >= 0) k.me(e.mode, e.effect) += 1.0;
  }
  return k;
}

}  // namespace fmea::solvers::testing
