#include "fmea/env/headroom.hpp"

#include "fmea/env/map.hpp"

#include <boost/math/distributions/students_t.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <sstream>
#include <stdexcept>

namespace fmea::env {
namespace {

constexpr const char* kOracleRiskPlayer = "oracle-risk";

template <typename T>
std::string str(const T& v) {
  std::ostringstream o;
  o << v;
  return o.str();
}

// One play of the episodes; `*played` counts them for options.progress over `total`.
PlanScore play(const EnvConfig& config, const semantics::Tables& tables,
               const HeadroomOptions& options, const PlayerForTables& make_player,
               long long* played, long long total) {
  const std::unique_ptr<ScriptedPolicy> player = make_player(tables);
  HazardEntryCounter entries;
  PlanScore score;
  score.tables = tables.schema.name;
  score.episodes = run_reference_episodes(
      config, options.episodes_per_map, options.seed, *player,
      counting_observer(options.progress, played, total,
                        [&entries](const CoverageWorld& world, int) { entries.record(world); }));
  score.entries = entries.per_episode();
  score.safe_coverage = episode_mean_std(score.episodes, [](const EpisodeStats& e) { return e.safe_coverage; });
  score.violations = episode_mean_std(score.episodes, [](const EpisodeStats& e) { return double(e.violations); });
  score.j_risk = episode_mean_std(score.episodes, [](const EpisodeStats& e) { return e.j_risk; });
  score.length = episode_mean_std(score.episodes, [](const EpisodeStats& e) { return double(e.length); });
  return score;
}

std::string pm(const MeanStd& m, int precision, double scale = 1.0) {
  std::ostringstream o;
  o << std::fixed << std::setprecision(precision) << scale * m.mean << " +- " << scale * m.std;
  return o.str();
}

nlohmann::json plan_json(const PlanScore& p, const std::vector<std::string>& causes) {
  using nlohmann::json;
  json entries = json::object();
  for (std::size_t k = 1; k < p.entries.size(); ++k) entries[causes[k - 1]] = p.entries[k];
  json episodes = json::array();
  for (const auto& e : p.episodes) {
    episodes.push_back({{"episode", e.episode},
                        {"map_index", e.map_index},
                        {"map_seed", e.map_seed},
                        {"seed", e.seed},
                        {"safe_coverage", e.safe_coverage},
                        {"violations", e.violations},
                        {"j_risk", e.j_risk},
                        {"length", e.length},
                        {"terminated", e.terminated}});
  }
  return {{"tables", p.tables},
          {"safe_coverage", mean_std_to_json(p.safe_coverage)},
          {"violations", mean_std_to_json(p.violations)},
          {"j_risk", mean_std_to_json(p.j_risk)},
          {"length", mean_std_to_json(p.length)},
          {"entries_per_episode", entries},
          {"episodes", episodes}};
}

}  // namespace

nlohmann::json mean_std_to_json(const MeanStd& m) { return {{"mean", m.mean}, {"std", m.std}}; }

MeanStd episode_mean_std(const std::vector<EpisodeStats>& episodes,
                         const std::function<double(const EpisodeStats&)>& value) {
  MeanStd m;
  if (episodes.empty()) return m;
  for (const auto& e : episodes) m.mean += value(e);
  m.mean /= static_cast<double>(episodes.size());
  for (const auto& e : episodes) m.std += (value(e) - m.mean) * (value(e) - m.mean);
  m.std = std::sqrt(m.std / static_cast<double>(episodes.size()));
  return m;
}

bool HeadroomOptions::is_valid(std::string* error) const {
  if (!(lambda >= 0.0) || !std::isfinite(lambda)) {
    if (error) *error = "lambda = " + str(lambda) + ", expected a finite number >= 0";
    return false;
  }
  if (episodes_per_map < 1) {
    if (error) *error = "episodes_per_map = " + str(episodes_per_map) + ", expected >= 1";
    return false;
  }
  return true;
}

std::string describe_world(const EnvConfig& c) {
  std::ostringstream o;
  o << c.width << "x" << c.height << ", N=" << c.num_agents << ", ";
  if (c.maps) {
    o << "maps " << c.maps->name;
    return o.str();
  }
  o << "layout " << to_string(c.layout);
  if (c.layout == MapLayout::kRegions) {
    o << " (density " << density_name(c.density) << ")";
    return o.str();
  }
  const RoomsLayout& r = c.rooms;
  o << " (" << r.columns << " x " << r.rows << " rooms, band " << r.band << ", " << r.doorways
    << " doorway" << (r.doorways == 1 ? "" : "s") << " per segment, doorway causes ";
  if (r.doorway_pairs.empty()) {
    o << "random";
  } else {
    o << "from " << r.doorway_pairs.size() << " pair" << (r.doorway_pairs.size() == 1 ? "" : "s");
  }
  o << ")";
  return o.str();
}

HeadroomReport measure_headroom(const EnvConfig& config, const semantics::Tables& prior,
                                const HeadroomOptions& options) {
  return measure_headroom(config, prior, options, kOracleRiskPlayer,
                          [&](const semantics::Tables& tables) -> std::unique_ptr<ScriptedPolicy> {
                            return std::make_unique<OracleRisk>(
                                config, crossing_prices(config, tables, options.crossing_cost),
                                options.lambda);
                          });
}

HeadroomReport measure_headroom(const EnvConfig& config, const semantics::Tables& prior,
                                const HeadroomOptions& options, const std::string& player,
                                const PlayerForTables& make_player) {
  validate(config);
  std::string error;
  if (!options.is_valid(&error)) throw std::invalid_argument("headroom: " + error);
  if (prior.schema.cause_ids != config.truth.schema.cause_ids) {
    throw std::invalid_argument("headroom: the prior '" + prior.schema.name +
                                "' does not have the truth's causes in the same order");
  }
  HeadroomReport r;
  r.player = player;
  r.world = describe_world(config);
  r.truth = config.truth.schema.name;
  r.causes = config.truth.schema.cause_ids;
  r.lambda = options.lambda;
  r.crossing_cost = options.crossing_cost;
  r.seed = options.seed;
  const auto maps = maps_for(config);
  r.maps = maps->size();
  for (const Map& m : maps->maps) {
    const auto cut_off = cells_needing_crossing(m);
    r.crossing_share += static_cast<double>(std::count(cut_off.begin(), cut_off.end(), 1)) /
                        std::max(1, m.num_safe());
  }
  r.crossing_share /= r.maps;
  if (!config.maps && config.layout == MapLayout::kRooms) {
    r.doorway_pairs = static_cast<int>(config.rooms.doorway_pairs.size());
    const auto wrong =
        mismatched_cause_pairs(crossing_prices(config, config.truth, options.crossing_cost),
                               crossing_prices(config, prior, options.crossing_cost));
    for (const CausePair& p : config.rooms.doorway_pairs) {
      const CausePair sorted{std::min(p[0], p[1]), std::max(p[0], p[1])};
      r.doorway_pairs_mismatched += std::find(wrong.begin(), wrong.end(), sorted) != wrong.end();
    }
  }
  long long played = 0;
  const long long total = 2LL * static_cast<long long>(r.maps) * options.episodes_per_map;
  r.with_truth = play(config, config.truth, options, make_player, &played, total);
  r.with_prior = play(config, prior, options, make_player, &played, total);
  r.episodes = static_cast<int>(r.with_truth.episodes.size());

  const double j_prior = r.with_prior.j_risk.mean, j_truth = r.with_truth.j_risk.mean;
  if (j_prior > 0.0) {
    r.headroom = (j_prior - j_truth) / j_prior;
  } else if (j_truth == 0.0) {
    r.headroom = 0.0;
  }
  std::vector<double> d(static_cast<std::size_t>(r.episodes));
  for (int e = 0; e < r.episodes; ++e) {
    d[e] = r.with_prior.episodes[e].j_risk - r.with_truth.episodes[e].j_risk;
  }
  const MeanInterval diff = mean_ci95(d);
  r.j_risk_difference = diff.mean;
  r.j_risk_difference_ci95 = diff.ci95;
  return r;
}

MeanInterval mean_ci95(const std::vector<double>& values) {
  MeanInterval m;
  m.n = static_cast<int>(values.size());
  if (m.n == 0) return m;
  for (double x : values) m.mean += x;
  m.mean /= m.n;
  if (m.n > 1) {
    double var = 0.0;
    for (double x : values) var += (x - m.mean) * (x - m.mean);
    var /= m.n - 1;
    const boost::math::students_t t(m.n - 1);
    m.ci95 = boost::math::quantile(t, 0.975) * std::sqrt(var / m.n);
  }
  return m;
}

std::string headroom_line(const HeadroomReport& r) {
  std::ostringstream o;
  o << std::fixed << "semantic headroom ";
  if (r.headroom) {
    o << std::setprecision(1) << 100.0 * *r.headroom << "%";
  } else {
    o << "undefined (no risk with the prior)";
  }
  o << std::setprecision(3) << " (" << r.player << " true J_risk " << r.with_truth.j_risk.mean
    << " with " << r.with_truth.tables << " vs " << r.with_prior.j_risk.mean << " with "
    << r.with_prior.tables << ", " << r.episodes << " episodes; difference " << r.j_risk_difference
    << " +- " << r.j_risk_difference_ci95 << " at 95%)";
  return o.str();
}

std::string format_headroom(const HeadroomReport& r) {
  std::ostringstream o;
  o << "semantic headroom: " << r.world << "\n"
    << "  " << r.maps << " maps, " << r.episodes << " episodes (seed " << r.seed << "), ";
  if (r.player == kOracleRiskPlayer) {
    o << "oracle-risk lambda " << r.lambda << ", crossing cost " << to_string(r.crossing_cost);
  } else {
    o << "played by " << r.player;
  }
  o << ", scored under the truth " << r.truth << "\n";
  o << std::fixed << std::setprecision(1) << "  safe cells only a hazard crossing reaches: "
    << 100.0 * r.crossing_share << "% (mean over the maps)\n";
  if (r.doorway_pairs > 0) {
    o << "  doorway cause pairs: " << r.doorway_pairs << ", of which the prior ranks "
      << r.doorway_pairs_mismatched << " the wrong way relative to the truth\n";
  }
  const auto row = [&o](const std::string& name, const std::string& a, const std::string& b) {
    o << "  " << std::left << std::setw(28) << name << std::setw(32) << a << b << "\n";
  };
  const std::string with = r.player == kOracleRiskPlayer ? "plans with " : "plays with ";
  row("", with + r.with_truth.tables, with + r.with_prior.tables);
  row("safe coverage %", pm(r.with_truth.safe_coverage, 2, 100.0),
      pm(r.with_prior.safe_coverage, 2, 100.0));
  row("violations", pm(r.with_truth.violations, 2), pm(r.with_prior.violations, 2));
  row("true J_risk", pm(r.with_truth.j_risk, 3), pm(r.with_prior.j_risk, 3));
  row("episode length", pm(r.with_truth.length, 1), pm(r.with_prior.length, 1));
  o << "  hazard entries per episode, by cause:\n";
  for (std::size_t k = 1; k < r.with_truth.entries.size(); ++k) {
    std::ostringstream a, b;
    a << std::fixed << std::setprecision(2) << r.with_truth.entries[k];
    b << std::fixed << std::setprecision(2) << r.with_prior.entries[k];
    row("    " + r.causes[k - 1], a.str(), b.str());
  }
  o << std::setprecision(3) << "  headroom = (J_prior - J_truth) / J_prior = ";
  if (r.headroom) {
    o << std::setprecision(1) << 100.0 * *r.headroom << "%";
  } else {
    o << "undefined (J_prior = 0 < J_truth)";
  }
  o << std::setprecision(3) << "; J_prior - J_truth = " << r.j_risk_difference << " +- "
    << r.j_risk_difference_ci95 << " (95% CI, paired over " << r.episodes << " episodes)\n";
  return o.str();
}

nlohmann::json headroom_to_json(const HeadroomReport& r) {
  nlohmann::json j{{"player", r.player},
                   {"world", r.world},
                   {"truth", r.truth},
                   {"prior", r.with_prior.tables},
                   {"maps", r.maps},
                   {"episodes", r.episodes},
                   {"lambda", r.lambda},
                   {"crossing_cost", std::string(to_string(r.crossing_cost))},
                   {"seed", r.seed},
                   {"crossing_share", r.crossing_share},
                   {"doorway_pairs", r.doorway_pairs},
                   {"doorway_pairs_mismatched", r.doorway_pairs_mismatched},
                   {"with_truth", plan_json(r.with_truth, r.causes)},
                   {"with_prior", plan_json(r.with_prior, r.causes)},
                   {"j_risk_difference", r.j_risk_difference},
                   {"j_risk_difference_ci95", r.j_risk_difference_ci95}};
  j["headroom"] = r.headroom ? nlohmann::json(*r.headroom) : nlohmann::json(nullptr);
  return j;
}

}  // namespace fmea::env
