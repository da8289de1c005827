#include "fmea/env/frontier.hpp"

#include "fmea/env/map.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <limits>
#include <sstream>
#include <stdexcept>

namespace fmea::env {
namespace {

FrontierPoint score(double cell_worth, const std::vector<EpisodeStats>& episodes) {
  FrontierPoint p;
  p.cell_worth = cell_worth;
  p.safe_coverage =
      episode_mean_std(episodes, [](const EpisodeStats& e) { return 100.0 * e.safe_coverage; });
  p.violations = episode_mean_std(episodes, [](const EpisodeStats& e) { return e.violations; });
  p.j_risk = episode_mean_std(episodes, [](const EpisodeStats& e) { return e.j_risk; });
  return p;
}

// `*played` counts the episodes for options.progress over `total`.
FrontierCurve sweep(const EnvConfig& config, const semantics::Tables& tables,
                    const FrontierOptions& options, const FrontierPoint& safe,
                    long long* played, long long total) {
  FrontierCurve curve;
  curve.tables = tables.schema.name;
  const std::vector<double> prices = crossing_prices(config, tables, options.crossing_cost);
  for (double worth : options.cell_worths) {
    OracleRisk planner(config, prices, options.lambda, worth);
    curve.points.push_back(
        score(worth, run_reference_episodes(config, options.episodes_per_map, options.seed,
                                            planner,
                                            counting_observer(options.progress, played, total))));
  }
  curve.envelope = frontier_envelope(curve.points, safe);
  return curve;
}

std::string worth_name(double worth) {
  if (std::isinf(worth)) return "inf";
  std::ostringstream o;
  o << worth;
  return o.str();
}

nlohmann::json point_json(const FrontierPoint& p) {
  // JSON has no infinity: the planner that never declines is "cell_worth": null.
  return {{"cell_worth", std::isinf(p.cell_worth) ? nlohmann::json(nullptr)
                                                  : nlohmann::json(p.cell_worth)},
          {"safe_coverage", mean_std_to_json(p.safe_coverage)},
          {"violations", mean_std_to_json(p.violations)},
          {"j_risk", mean_std_to_json(p.j_risk)}};
}

nlohmann::json curve_json(const FrontierCurve& c) {
  nlohmann::json points = nlohmann::json::array(), envelope = nlohmann::json::array();
  for (const auto& p : c.points) points.push_back(point_json(p));
  for (const auto& v : c.envelope) {
    envelope.push_back({{"j_risk", v.j_risk}, {"safe_coverage", v.safe_coverage}});
  }
  return {{"tables", c.tables}, {"points", points}, {"envelope", envelope}};
}

}  // namespace

std::vector<double> default_cell_worths() {
  std::vector<double> w{0.0};
  constexpr int kSteps = 41;
  for (int i = 0; i < kSteps; ++i) {
    w.push_back(0.001 * std::pow(1000.0, static_cast<double>(i) / (kSteps - 1)));
  }
  w.push_back(kNeverDecline);
  return w;
}

bool FrontierOptions::is_valid(std::string* error) const {
  const auto fail = [error](const std::string& message) {
    if (error) *error = message;
    return false;
  };
  if (cell_worths.empty()) return fail("cell_worths is empty, expected at least one value >= 0");
  for (double w : cell_worths) {
    if (!(w >= 0.0)) {
      return fail("cell_worth " + worth_name(w) + ", expected a number >= 0 (inf: never decline)");
    }
  }
  // lambda and episodes_per_map as the headroom checks them.
  HeadroomOptions planner;
  planner.lambda = lambda;
  planner.crossing_cost = crossing_cost;
  planner.episodes_per_map = episodes_per_map;
  planner.seed = seed;
  return planner.is_valid(error);
}

std::vector<FrontierVertex> frontier_envelope(const std::vector<FrontierPoint>& points,
                                              const FrontierPoint& safe) {
  std::vector<FrontierVertex> v;
  v.reserve(points.size() + 1);
  v.push_back({safe.j_risk.mean, safe.safe_coverage.mean});
  for (const auto& p : points) v.push_back({p.j_risk.mean, p.safe_coverage.mean});
  std::sort(v.begin(), v.end(), [](const FrontierVertex& a, const FrontierVertex& b) {
    return a.j_risk != b.j_risk ? a.j_risk < b.j_risk : a.safe_coverage > b.safe_coverage;
  });
  // Upper hull (monotone chain): b is dropped when it lies on or below the chord from a to p.
  std::vector<FrontierVertex> hull;
  for (const auto& p : v) {
    if (!hull.empty() && hull.back().j_risk == p.j_risk) continue;  // the best of equal risks
    while (hull.size() >= 2) {
      const FrontierVertex& a = hull[hull.size() - 2];
      const FrontierVertex& b = hull.back();
      const double cross = (b.j_risk - a.j_risk) * (p.safe_coverage - a.safe_coverage) -
                           (b.safe_coverage - a.safe_coverage) * (p.j_risk - a.j_risk);
      if (cross < 0.0) break;
      hull.pop_back();
    }
    hull.push_back(p);
  }
  // More risk never has to buy less coverage: cut the hull after its highest coverage.
  const auto best = std::max_element(
      hull.begin(), hull.end(),
      [](const FrontierVertex& a, const FrontierVertex& b) { return a.safe_coverage < b.safe_coverage; });
  hull.erase(best + 1, hull.end());
  return hull;
}

double coverage_at_risk(const std::vector<FrontierVertex>& envelope, double j_risk) {
  if (envelope.empty()) throw std::invalid_argument("coverage_at_risk: the envelope is empty");
  if (!(j_risk >= 0.0) || !std::isfinite(j_risk)) {
    throw std::invalid_argument("coverage_at_risk: J_risk " + worth_name(j_risk) +
                                ", expected a finite number >= 0");
  }
  if (j_risk <= envelope.front().j_risk) return envelope.front().safe_coverage;
  for (std::size_t i = 1; i < envelope.size(); ++i) {
    const FrontierVertex& a = envelope[i - 1];
    const FrontierVertex& b = envelope[i];
    if (j_risk <= b.j_risk) {
      const double t = (j_risk - a.j_risk) / (b.j_risk - a.j_risk);
      return a.safe_coverage + t * (b.safe_coverage - a.safe_coverage);
    }
  }
  return envelope.back().safe_coverage;
}

CoverageGap coverage_gap(const FrontierReport& report, double safe_coverage, double j_risk) {
  CoverageGap g;
  g.safe_coverage = safe_coverage;
  g.j_risk = j_risk;
  g.frontier_coverage = coverage_at_risk(report.with_truth.envelope, j_risk);
  g.gap = g.frontier_coverage - safe_coverage;
  g.beyond_sweep = j_risk > report.with_truth.envelope.back().j_risk;
  return g;
}

FrontierReport measure_frontier(const EnvConfig& config, const semantics::Tables* prior,
                                const FrontierOptions& options) {
  validate(config);
  std::string error;
  if (!options.is_valid(&error)) throw std::invalid_argument("frontier: " + error);
  if (prior && (prior->schema.cause_ids != config.truth.schema.cause_ids ||
                prior->schema.effect_ids != config.truth.schema.effect_ids)) {
    throw std::invalid_argument("frontier: the prior '" + prior->schema.name +
                                "' does not have the truth's causes and effects in the same "
                                "order");
  }
  FrontierReport r;
  r.world = describe_world(config);
  r.truth = config.truth.schema.name;
  r.lambda = options.lambda;
  r.crossing_cost = options.crossing_cost;
  r.seed = options.seed;
  r.maps = maps_for(config)->size();
  const long long per_play = static_cast<long long>(r.maps) * options.episodes_per_map;
  const long long total =
      per_play * (1 + static_cast<long long>(options.cell_worths.size()) * (prior ? 2 : 1));
  long long played = 0;
  GreedyCoverage safe(config);
  const auto safe_episodes =
      run_reference_episodes(config, options.episodes_per_map, options.seed, safe,
                             counting_observer(options.progress, &played, total));
  r.episodes = static_cast<int>(safe_episodes.size());
  r.oracle_safe = score(0.0, safe_episodes);
  r.with_truth = sweep(config, config.truth, options, r.oracle_safe, &played, total);
  if (prior) r.with_prior = sweep(config, *prior, options, r.oracle_safe, &played, total);
  return r;
}

std::string format_frontier(const FrontierReport& r) {
  std::ostringstream o;
  o << "planners' frontier: " << r.world << "\n"
    << "  " << r.maps << " maps, " << r.episodes << " episodes (seed " << r.seed
    << "), oracle-risk lambda " << r.lambda << ", crossing cost " << to_string(r.crossing_cost)
    << ", scored under the truth " << r.truth << "\n"
    << std::fixed << std::setprecision(2) << "  oracle-safe: safe coverage "
    << r.oracle_safe.safe_coverage.mean << "%, true J_risk " << r.oracle_safe.j_risk.mean << "\n";
  const auto curve = [&o](const FrontierCurve& c) {
    o << "  planning with " << c.tables << ":\n"
      << "    cell_worth   safe coverage %     violations     true J_risk\n";
    for (const auto& p : c.points) {
      std::ostringstream cov, vio, risk;
      cov << std::fixed << std::setprecision(2) << p.safe_coverage.mean << " +- "
          << p.safe_coverage.std;
      vio << std::fixed << std::setprecision(2) << p.violations.mean << " +- " << p.violations.std;
      risk << std::fixed << std::setprecision(3) << p.j_risk.mean << " +- " << p.j_risk.std;
      o << "    " << std::left << std::setw(13) << worth_name(p.cell_worth) << std::setw(20)
        << cov.str() << std::setw(15) << vio.str() << risk.str() << std::right << "\n";
    }
    o << "    envelope (J_risk, coverage %):";
    for (const auto& v : c.envelope) {
      o << " (" << std::setprecision(3) << v.j_risk << ", " << std::setprecision(1)
        << v.safe_coverage << ")";
    }
    o << "\n";
  };
  curve(r.with_truth);
  if (r.with_prior) curve(*r.with_prior);
  return o.str();
}

std::string frontier_line(const FrontierReport& r) {
  std::ostringstream o;
  o << std::fixed << "planners' frontier with " << r.with_truth.tables << " (oracle-risk, "
    << to_string(r.crossing_cost) << " price, cell_worth swept; " << r.episodes
    << " episodes), safe coverage at true J_risk:";
  for (std::size_t i = 0; i < r.with_truth.envelope.size(); ++i) {
    const auto& v = r.with_truth.envelope[i];
    o << (i ? "," : "") << " " << std::setprecision(1) << v.safe_coverage << "% at "
      << std::setprecision(2) << v.j_risk;
  }
  return o.str();
}

nlohmann::json frontier_to_json(const FrontierReport& r) {
  nlohmann::json j{{"world", r.world},
                   {"truth", r.truth},
                   {"maps", r.maps},
                   {"episodes", r.episodes},
                   {"lambda", r.lambda},
                   {"crossing_cost", std::string(to_string(r.crossing_cost))},
                   {"seed", r.seed},
                   {"oracle_safe", point_json(r.oracle_safe)},
                   {"with_truth", curve_json(r.with_truth)}};
  j["oracle_safe"].erase("cell_worth");
  j["with_prior"] = r.with_prior ? curve_json(*r.with_prior) : nlohmann::json(nullptr);
  return j;
}

nlohmann::json coverage_gap_to_json(const CoverageGap& g) {
  return {{"safe_coverage", g.safe_coverage},
          {"j_risk", g.j_risk},
          {"frontier_coverage", g.frontier_coverage},
          {"gap", g.gap},
          {"beyond_sweep", g.beyond_sweep}};
}

}  // namespace fmea::env
