// Graphs and beliefs for the semantics tests: random graphs of a given shape (with structural
// zeros), and the shapes every behaviour is tested over (2x2x2, the paper's 6x5x4, 30x20x10).
#pragma once

#include "fmea/semantics/graph.hpp"
#include "fmea/semantics/presets.hpp"
#include "fmea/semantics/tables.hpp"

#include <algorithm>
#include <cstdint>
#include <ostream>
#include <random>
#include <string>
#include <vector>

namespace fmea::semantics::testing {

struct Shape {
  std::string name;
  int causes = 0, modes = 0, effects = 0;
};
// How GoogleTest prints a Shape parameter.
inline void PrintTo(const Shape& shape, std::ostream* os) { *os << shape.name; }

// prefix followed by i ("c3"). Appending avoids a GCC 12 -Wrestrict false positive on
// "literal" + std::to_string(i).
inline std::string numbered(const char* prefix, int i) {
  std::string s(prefix);
  s += std::to_string(i);
  return s;
}

// A random row over `n` columns: each column is a structural zero with probability
// `zero_fraction`, at least one column is supported, and supported entries are positive and sum
// to 1 (up to rounding).
inline std::vector<double> random_row(int n, double zero_fraction, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<double> row(n, 0.0);
  bool any = false;
  for (int k = 0; k < n; ++k) {
    if (u(rng) >= zero_fraction) {
      row[k] = 0.05 + u(rng);
      any = true;
    }
  }
  if (!any) row[std::uniform_int_distribution<int>(0, n - 1)(rng)] = 1.0;
  double sum = 0.0;
  for (double x : row) sum += x;
  for (double& x : row) x /= sum;
  return row;
}

// A validated random graph: causes c0.., modes m0.., effects e0.., labels on every other node,
// severities in [0, 1], structural zeros with probability `zero_fraction` per entry.
inline FmeaGraph random_graph(int num_causes, int num_modes, int num_effects, std::uint64_t seed,
                              double zero_fraction = 0.3) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::string name = numbered("random_", num_causes);
  name += numbered("x", num_modes);
  name += numbered("x", num_effects);
  FmeaGraph g(name);
  std::vector<NodeRef> causes, modes, effects;
  for (int c = 0; c < num_causes; ++c) {
    causes.push_back(g.cause(numbered("c", c), c % 2 ? numbered("Cause ", c) : ""));
  }
  for (int m = 0; m < num_modes; ++m) {
    modes.push_back(g.mode(numbered("m", m), m % 2 ? "" : numbered("Mode ", m)));
  }
  for (int e = 0; e < num_effects; ++e) {
    effects.push_back(g.effect(numbered("e", e), u(rng), e % 2 ? "Effect" : ""));
  }
  for (int c = 0; c < num_causes; ++c) {
    const auto row = random_row(num_modes, zero_fraction, rng);
    for (int m = 0; m < num_modes; ++m) {
      if (row[m] > 0.0) causes[c].leads_to(modes[m], row[m]);
    }
  }
  for (int m = 0; m < num_modes; ++m) {
    const auto row = random_row(num_effects, zero_fraction, rng);
    for (int e = 0; e < num_effects; ++e) {
      if (row[e] > 0.0) modes[m].leads_to(effects[e], row[e]);
    }
  }
  g.validate();
  return g;
}

inline Tables random_tables(int num_causes, int num_modes, int num_effects, std::uint64_t seed,
                            double zero_fraction = 0.3) {
  return tables_from_graph(random_graph(num_causes, num_modes, num_effects, seed, zero_fraction));
}

// The shapes behaviours are tested over. The 2x2x2 one is dense; the 30x20x10 one has structural
// zeros.
inline std::vector<Shape> test_shapes() {
  return {{"dense_2x2x2", 2, 2, 2}, {"paper_6x5x4", 6, 5, 4}, {"random_30x20x10", 30, 20, 10}};
}

// The tables of a shape: the paper-true preset for 6x5x4, random tables otherwise.
inline Tables shape_tables(const Shape& shape, std::uint64_t seed = 17) {
  if (shape.name == "paper_6x5x4") return tables_from_graph(load_preset("paper-true"));
  const double zeros = shape.causes >= 30 ? 0.4 : 0.0;
  return random_tables(shape.causes, shape.modes, shape.effects, seed, zeros);
}

// `batch` random cause beliefs (rows on the simplex), one with all mass on one cause.
inline Matrix random_beliefs(int batch, int num_causes, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Matrix b(batch, num_causes);
  for (int r = 0; r < batch; ++r) {
    double sum = 0.0;
    for (int c = 0; c < num_causes; ++c) sum += (b(r, c) = u(rng));
    b.row(r) /= sum;
  }
  if (batch > 0) {
    b.row(0).setZero();
    b(0, num_causes - 1) = 1.0;
  }
  return b;
}

inline Vector random_prior(int num_causes, std::uint64_t seed) {
  return random_beliefs(2, num_causes, seed).row(1).transpose();
}

inline int count_structural_zeros(const Tables& t) {
  return static_cast<int>((!t.cm_support.array()).count() + (!t.me_support.array()).count());
}

}  // namespace fmea::semantics::testing
