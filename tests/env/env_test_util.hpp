// Shared helpers of the env tests: hand-made worlds and tables with one effect per cause.
#pragma once

#include "fmea/env/config.hpp"
#include "fmea/env/map.hpp"
#include "fmea/semantics/graph.hpp"
#include "fmea/semantics/tables.hpp"

#include <cmath>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace fmea::env::testing {

// Four causes, each leading with certainty to one mode and one effect:
// class 1 -> delay (0.1), 2 -> coverage_loss (0.2), 3 -> damage (0.5), 4 -> abort (1.0).
inline semantics::Tables one_effect_tables() {
  semantics::FmeaGraph g("one-effect");
  const char* names[] = {"delay", "coverage_loss", "damage", "abort"};
  const double severity[] = {0.1, 0.2, 0.5, 1.0};
  for (int k = 0; k < 4; ++k) {
    auto e = g.effect(names[k], severity[k]);
    auto m = g.mode(std::string("m_") + names[k]);
    g.cause(std::string("c_") + names[k]).leads_to(m, 1.0);
    m.leads_to(e, 1.0);
  }
  return semantics::tables_from_graph(g);
}

// The quick setting of docs/RESULTS.md: 10x10, N = 3, T_max 200, the 20 training maps.
inline EnvConfig quick_setting(MapLayout layout) {
  EnvConfig c;
  c.width = c.height = 10;
  c.num_agents = 3;
  c.t_max = 200;
  c.layout = layout;
  return c;
}

// A config playing exactly `rows` (see map_from_rows) with agents on `starts`, in that order,
// with no end but the last agent's abort.
inline EnvConfig hand_config(const std::vector<std::string>& rows, std::vector<Cell> starts,
                             semantics::Tables truth, int r_obs = 1) {
  EnvConfig c;
  c.truth = std::move(truth);
  c.width = static_cast<int>(rows[0].size());
  c.height = static_cast<int>(rows.size());
  c.num_agents = static_cast<int>(starts.size());
  c.r_obs = r_obs;
  c.r_com = 2;
  c.randomize_starts = false;
  // Tests that want an end set these themselves.
  c.t_max = 1'000'000;
  c.terminate_on_coverage = false;
  auto set = std::make_shared<MapSet>();
  set->name = "hand";
  set->maps.push_back(map_from_rows(rows, c.truth.num_causes(), std::move(starts)));
  c.maps = set;
  return c;
}

// |observed - expected| <= z standard errors of a proportion over n draws.
inline bool within_sampling_error(double observed, double p, double n, double z = 5.0) {
  const double sigma = std::sqrt(std::max(p * (1.0 - p), 1e-12) / n);
  return std::abs(observed - p) <= z * sigma + 1e-12;
}

// FNV-1a over raw bytes.
struct Hasher {
  std::uint64_t h = 1469598103934665603ULL;
  void bytes(const void* data, std::size_t n) {
    const auto* p = static_cast<const unsigned char*>(data);
    for (std::size_t i = 0; i < n; ++i) {
      h ^= p[i];
      h *= 1099511628211ULL;
    }
  }
  template <typename T>
  void span(const T& s) {
    bytes(s.data(), s.size() * sizeof(s[0]));
  }
};

}  // namespace fmea::env::testing
