// Writing the reproduced tables: per cell, the per-seed means of the evaluation reports, then
// mean +- sample std over seeds, beside the paper's numbers.
#include "fmea/experiments/figures.hpp"
#include "fmea/experiments/reproduce.hpp"

#include "runs.hpp"
#include "table_specs.hpp"

#include "fmea/env/config.hpp"
#include "fmea/env/frontier.hpp"
#include "fmea/env/headroom.hpp"
#include "fmea/env/scripted.hpp"
#include "fmea/semantics/csv.hpp"
#include "fmea/semantics/json_io.hpp"
#include "fmea/semantics/presets.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <array>
#include <cstdint>
#include <map>
#include <tuple>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <sstream>
#include <thread>

namespace fmea::experiments {
namespace {

namespace fs = std::filesystem;
using internal::PaperValue;
using semantics::Tables;

struct Stat {
  double mean = 0.0, std = 0.0;
  int n = 0;
};

// Mean and sample standard deviation (0 for one value).
Stat stat(const std::vector<double>& v) {
  Stat s;
  s.n = static_cast<int>(v.size());
  if (v.empty()) return s;
  for (double x : v) s.mean += x;
  s.mean /= s.n;
  if (s.n > 1) {
    for (double x : v) s.std += (x - s.mean) * (x - s.mean);
    s.std = std::sqrt(s.std / (s.n - 1));
  }
  return s;
}

std::string fixed(double x, int digits = 2) {
  std::ostringstream o;
  o << std::fixed << std::setprecision(digits) << x;
  return o.str();
}

std::string pm(double mean, double std, int digits = 2) {
  return fixed(mean, digits) + " ± " + fixed(std, digits);
}

// CSV field: quoted when needed, inert when a spreadsheet would run it (semantics/csv.hpp).
std::string csv(const std::string& s) { return semantics::csv_field(s); }

std::string join(const std::vector<std::string>& v, const std::string& sep) {
  std::string s;
  for (std::size_t i = 0; i < v.size(); ++i) s += (i ? sep : "") + v[i];
  return s;
}

// The three metrics of one cell over the seeds whose reports exist.
struct CellResult {
  Stat coverage, violations, risk;
  int expected = 0;  // seeds planned
  std::vector<std::pair<double, double>> seed_points;  // (coverage %, J_risk) per seed read
};

CellResult read_cell(const internal::Group& group, const ReproduceOptions& o) {
  std::vector<double> g, v, r;
  CellResult c;
  for (int seed = 1; seed <= o.seeds; ++seed) {
    const std::string path = internal::planned_run(group.train, seed, o.out).out + "/" +
                             internal::eval_file(group.eval);
    ++c.expected;
    std::ifstream in(path);
    if (!in) continue;
    const auto j = nlohmann::json::parse(in);
    g.push_back(j.at("safe_coverage_percent").at("mean").get<double>());
    v.push_back(j.at("violations").at("mean").get<double>());
    r.push_back(j.at("true_risk").at("mean").get<double>());
    c.seed_points.emplace_back(g.back(), r.back());
  }
  c.coverage = stat(g);
  c.violations = stat(v);
  c.risk = stat(r);
  return c;
}

std::string ours(const Stat& s, int expected) {
  if (s.n == 0) return "missing";
  std::string t = pm(s.mean, s.std);
  if (s.n < expected) t += " (" + std::to_string(s.n) + "/" + std::to_string(expected) + " seeds)";
  return t;
}

std::string paper_text(const std::optional<internal::PaperCell>& p, int metric) {
  if (!p) return "—";
  const PaperValue& v = metric == 0 ? p->coverage : metric == 1 ? p->violations : p->risk;
  return pm(v.mean, v.std);
}

struct Written {
  std::string markdown;
  bool complete = true;
};

// The reference planners (issue 12) in the world of each group of a row: what the world allows
// with the full map (oracle-safe, and oracle-risk planning with the world's true w_k) and with one
// agent's view (local-greedy). They play the suite's test episodes; nothing is trained.
struct ReferenceRow {
  std::vector<std::string> labels;
  std::vector<policy::EvalResult> groups;  // one per group of the table's rows
};

// What makes two rows' reference rows the same: the worlds and episodes their groups play (the
// PM prior does not matter: the references plan with the truth).
std::string world_key(const internal::Row& row) {
  std::string key;
  for (const auto& g : row.groups) {
    policy::EvalOptions e = g.eval;
    e.prior.clear();
    key += env::env_config_to_json(policy::suite_env_config(g.train, e)) + "|" +
           policy::eval_options_to_json(e).dump() + "\n";
  }
  return key;
}

std::vector<ReferenceRow> reference_rows(const internal::TableSpec& spec) {
  static const env::ReferencePolicy policies[] = {env::ReferencePolicy::kOracleSafe,
                                                  env::ReferencePolicy::kOracleRisk,
                                                  env::ReferencePolicy::kLocalGreedy};
  std::vector<ReferenceRow> out;
  std::vector<std::string> seen;
  for (const auto& row : spec.rows) {
    const std::string key = world_key(row);
    if (std::find(seen.begin(), seen.end(), key) != seen.end()) continue;
    seen.push_back(key);
    for (const auto p : policies) {
      const std::string name = std::string(env::to_string(p)) + " (reference)";
      ReferenceRow r;
      const std::size_t n = spec.label_columns.size();
      const std::size_t world = static_cast<std::size_t>(spec.world_labels);
      r.labels.assign(n, "—");
      for (std::size_t i = 0; i < world && i < n; ++i) r.labels[i] = row.labels[i];
      if (world < n) {
        r.labels[world] = name;
      } else {
        r.labels[n - 1] += " · " + name;
      }
      for (const auto& g : row.groups) {
        // oracle-risk plans with the world's truth (in PM too); the others take no tables.
        const std::string planning =
            p == env::ReferencePolicy::kOracleRisk ? g.train.world_graph : std::string();
        r.groups.push_back(
            policy::evaluate_reference(g.train, p, planning, env::kDefaultRiskLambda, g.eval));
      }
      out.push_back(std::move(r));
    }
  }
  return out;
}

// The semantic headroom (issue 13, env/headroom.hpp) of each distinct (world, training prior)
// of the table whose prior is not the world's truth: what a planner that sees the whole map saves
// in true J_risk by planning with the truth instead of that prior, on the suite's test maps
// (10 episodes per map: one is too noisy). Near 0, no method can show an effect of correcting
// the prior in that world.
std::vector<std::string> headroom_lines(const internal::TableSpec& spec) {
  std::vector<std::string> lines, seen;
  for (const auto& row : spec.rows) {
    for (const auto& g : row.groups) {
      const auto& c = g.train;
      if (!internal::uses_prior(c) || c.prior_graph == c.world_graph) continue;
      policy::EvalOptions e = g.eval;
      e.suite = "ID";
      e.prior.clear();
      const env::EnvConfig world = policy::suite_env_config(c, e);
      const std::string key = env::env_config_to_json(world) + "|" + c.prior_graph;
      if (std::find(seen.begin(), seen.end(), key) != seen.end()) continue;
      seen.push_back(key);
      env::HeadroomOptions h;
      h.episodes_per_map = 10;
      const auto prior =
          semantics::tables_from_graph(semantics::load_graph_or_preset(c.prior_graph));
      const auto report = env::measure_headroom(world, prior, h);
      lines.push_back(env::describe_world(world) + ", prior " + internal::prior_tag(c.prior_graph) +
                      ": " + env::headroom_line(report));
    }
  }
  return lines;
}

// The planners' frontier (issue 27, env/frontier.hpp) of each distinct rooms world and suite of
// the table, on the suite's own test episodes, and each method's coverage gap at equal risk
// there: the truth planners' frontier coverage at a seed's J_risk minus that seed's coverage,
// mean +- std over the seeds. Only the rooms layout: in regions no safe cell needs a crossing and
// the frontier is one point (oracle-safe's).
std::string frontier_block(const internal::TableSpec& spec, const ReproduceOptions& o) {
  std::vector<std::pair<std::string, env::FrontierReport>> frontiers;
  std::ostringstream lines, gaps;
  for (const auto& row : spec.rows) {
    for (const auto& g : row.groups) {
      if (g.train.layout != "rooms" || g.eval.suite == "SN") continue;
      const env::EnvConfig world = policy::suite_env_config(g.train, g.eval);
      const std::string key = env::env_config_to_json(world) + "|" + std::to_string(g.eval.seed) +
                              "|" + std::to_string(g.eval.episodes_per_map);
      auto it = std::find_if(frontiers.begin(), frontiers.end(),
                             [&](const auto& f) { return f.first == key; });
      if (it == frontiers.end()) {
        env::FrontierOptions f;
        f.seed = g.eval.seed;
        f.episodes_per_map = g.eval.episodes_per_map;
        frontiers.emplace_back(key, env::measure_frontier(world, nullptr, f));
        it = std::prev(frontiers.end());
        lines << "Planners' frontier, " << env::describe_world(world)
              << (g.column.empty() ? "" : ", suite " + g.column) << ": "
              << env::frontier_line(it->second) << "\n\n";
      }
      const CellResult r = read_cell(g, o);
      std::vector<double> per_seed;
      for (const auto& [coverage, risk] : r.seed_points) {
        per_seed.push_back(env::coverage_gap(it->second, coverage, risk).gap);
      }
      const Stat s = stat(per_seed);
      gaps << "| " << join(row.labels, " | ") << " | " << (g.column.empty() ? "-" : g.column)
           << " | " << ours(s, r.expected) << " |\n";
    }
  }
  if (frontiers.empty()) return "";
  std::string header = join(spec.label_columns, " | ");
  std::string rule;
  for (std::size_t i = 0; i < spec.label_columns.size() + 2; ++i) rule += "---|";
  return lines.str() +
         "Coverage gap at equal risk (points): the truth planners' frontier coverage at a seed's "
         "true J_risk minus its safe coverage, mean ± std over seeds (0: on the frontier).\n\n| " +
         header + " | Suite | coverage gap |\n|" + rule + "\n" + gaps.str() + "\n";
}

// Paired differences between methods (issue 13): FMEA-Net minus Static-FMEA and minus the
// scalar risk penalty, in the same world (the rows' world labels) and suite. The unit of pairing
// is (training seed, test map): both methods' reports of a seed play the same test episodes, so
// each unit is the difference of the two methods' means over that map's episodes. Beside that
// interval (n = seeds x maps, the issue's), one over the per-seed differences (n = seeds), which
// also carries the seed-to-seed spread of training and is the wider of the two when that spread
// dominates.
using UnitKey = std::tuple<int, int, std::uint64_t>;  // seed, map index, map seed
using UnitMeans = std::map<UnitKey, std::array<double, 3>>;

// Per (seed, test map): the mean safe coverage (%), violations and true J_risk over that map's
// episodes in the first round of the cell's reports (deployment rounds after it play the maps
// again).
UnitMeans read_unit_means(const internal::Group& group, const ReproduceOptions& o) {
  UnitMeans out;
  for (int seed = 1; seed <= o.seeds; ++seed) {
    const std::string path = internal::planned_run(group.train, seed, o.out).out + "/" +
                             internal::eval_file(group.eval);
    if (!fs::exists(path)) continue;
    const nlohmann::json j = internal::read_json(path);
    std::map<UnitKey, std::pair<std::array<double, 3>, int>> sums;
    try {
      const auto& options = j.at("options");
      const std::size_t first_round = options.at("num_maps").get<std::size_t>() *
                                      options.at("episodes_per_map").get<std::size_t>();
      const auto& episodes = j.at("episodes");
      for (std::size_t i = 0; i < episodes.size() && i < first_round; ++i) {
        const auto& e = episodes[i];
        auto& [sum, count] = sums[{seed, e.at("map_index").get<int>(),
                                   e.at("map_seed").get<std::uint64_t>()}];
        sum[0] += 100.0 * e.at("safe_coverage").get<double>();
        sum[1] += e.at("violations").get<double>();
        sum[2] += e.at("j_risk").get<double>();
        ++count;
      }
    } catch (const nlohmann::json::exception& e) {
      throw std::runtime_error(path + ": not an evaluation report with its episodes (" +
                               e.what() + ")");
    }
    for (const auto& [key, value] : sums) {
      out[key] = {value.first[0] / value.second, value.first[1] / value.second,
                  value.first[2] / value.second};
    }
  }
  return out;
}

std::string method_of(const internal::Row& row) { return row.groups.front().train.method; }

std::string signed_fixed(double x) { return (x >= 0.0 ? "+" : "") + fixed(x); }

std::string interval_text(const env::MeanInterval& m) {
  return "[" + signed_fixed(m.mean - m.ci95) + ", " + signed_fixed(m.mean + m.ci95) + "]";
}

// The Markdown section (empty when the table pairs no such rows) and OUT/table_<ID>_differences.csv.
std::string write_differences(const internal::TableSpec& spec, const ReproduceOptions& o) {
  static const char* metrics[] = {"G_safe", "V", "sum rho (J_risk)"};
  const std::size_t world = static_cast<std::size_t>(spec.world_labels);
  std::ostringstream md, cv;
  cv << "world,difference,column,metric,mean,ci95_low,ci95_high,units,seed_mean,seed_ci95_low,"
        "seed_ci95_high,seeds\n";
  // Each cell's reports are read once: an FMEA-Net row is paired with two baselines.
  std::map<const internal::Group*, UnitMeans> read;
  auto units_of = [&](const internal::Group& g) -> const UnitMeans& {
    auto it = read.find(&g);
    if (it == read.end()) it = read.emplace(&g, read_unit_means(g, o)).first;
    return it->second;
  };
  auto csv_interval = [](const env::MeanInterval& m) {
    return (m.n ? fixed(m.mean, 4) + "," + fixed(m.mean - m.ci95, 4) + "," +
                      fixed(m.mean + m.ci95, 4)
                : std::string(",,")) +
           "," + std::to_string(m.n);
  };
  bool any = false;
  for (const auto& a : spec.rows) {
    if (method_of(a) != "fmea-net") continue;
    const std::vector<std::string> world_text(a.labels.begin(),
                                              a.labels.begin() + std::min(world, a.labels.size()));
    for (const auto& b : spec.rows) {
      const std::string m = method_of(b);
      if (m != "static-fmea" && m != "scalar-penalty") continue;
      if (!std::equal(world_text.begin(), world_text.end(), b.labels.begin())) continue;
      const std::string pair = "fmea-net - " + m;
      for (std::size_t gi = 0; gi < a.groups.size() && gi < b.groups.size(); ++gi) {
        const UnitMeans& ua = units_of(a.groups[gi]);
        const UnitMeans& ub = units_of(b.groups[gi]);
        std::vector<std::string> cells = world_text;
        cells.push_back(pair);
        if (!a.groups[gi].column.empty()) cells.push_back(a.groups[gi].column);
        for (int k = 0; k < 3; ++k) {
          std::vector<double> units;
          std::map<int, std::pair<double, int>> by_seed;
          for (const auto& [key, va] : ua) {
            const auto it = ub.find(key);
            if (it == ub.end()) continue;
            const double d = va[k] - it->second[k];
            units.push_back(d);
            auto& [sum, count] = by_seed[std::get<0>(key)];
            sum += d;
            ++count;
          }
          std::vector<double> seeds;
          for (const auto& [seed, sc] : by_seed) seeds.push_back(sc.first / sc.second);
          const env::MeanInterval u = env::mean_ci95(units), s = env::mean_ci95(seeds);
          if (u.n == 0) {
            cells.push_back("missing");
          } else {
            cells.push_back(signed_fixed(u.mean) + " " + interval_text(u) + "<br>by seed " +
                            interval_text(s));
          }
          cv << csv(join(world_text, " ")) << "," << csv(pair) << "," << csv(a.groups[gi].column)
             << "," << csv(metrics[k]) << "," << csv_interval(u) << "," << csv_interval(s)
             << "\n";
        }
        if (!any) {
          std::vector<std::string> header(spec.label_columns.begin(),
                                          spec.label_columns.begin() +
                                              std::min(world, spec.label_columns.size()));
          header.push_back("Difference");
          if (!a.groups[gi].column.empty()) header.push_back("Suite");
          for (const char* metric : metrics) header.push_back(metric);
          md << "Differences between methods: mean over (training seed, test map) pairs, both "
                "methods playing the same test episodes, with its 95% Student-t interval; "
                "\"by seed\": the interval over the per-seed differences (n = seeds), which "
                "also carries the seed-to-seed spread of training.\n\n| "
             << join(header, " | ") << " |\n|";
          for (std::size_t i = 0; i < header.size(); ++i) md << "---|";
          md << "\n";
          any = true;
        }
        md << "| " << join(cells, " | ") << " |\n";
      }
    }
  }
  if (!any) return "";
  semantics::write_file_atomic(o.out + "/table_" + spec.id + "_differences.csv", cv.str());
  md << "\n";
  return md.str();
}

// Tables II-VI and IX.
Written write_metric_table(const internal::TableSpec& spec, const ReproduceOptions& o,
                           const ReproducePreset& preset) {
  static const char* metrics[] = {"G_safe", "V", "sum rho (J_risk)"};
  std::ostringstream md, cv;
  Written w;
  md << "### Table " << spec.id << ": " << spec.title << "\n\n"
     << "Preset `" << preset.name << "` (" << preset_text(preset, o.sets) << "), " << o.seeds
     << " training seed(s), " << preset.eval_maps << " test maps x " << preset.episodes_per_map
     << " episode(s) per seed. Protocol: " << spec.protocol
     << ". Cells: ours, mean ± std over seeds; the paper's value below it. Reference rows: "
        "planners that train nothing (oracle-safe and oracle-risk see the whole map, oracle-risk "
        "plans with the world's true w_k and lambda "
     << fixed(env::kDefaultRiskLambda, 0)
     << "; local-greedy sees one agent's view), mean ± std over the same test episodes.\n\n";
  // Header.
  std::vector<std::string> header = spec.label_columns, csv_header = spec.label_columns;
  for (const auto& g : spec.rows.front().groups) {
    for (const char* m : metrics) {
      const std::string name = (g.column.empty() ? "" : g.column + " ") + m;
      header.push_back(name);
      for (const char* suffix : {" mean", " std", " seeds", " paper mean", " paper std"}) {
        csv_header.push_back(name + suffix);
      }
    }
  }
  for (const auto& line : headroom_lines(spec)) md << "Semantic headroom, " << line << "\n\n";
  md << "| " << join(header, " | ") << " |\n|";
  for (std::size_t i = 0; i < header.size(); ++i) md << "---|";
  md << "\n";
  cv << join([&] {
    std::vector<std::string> q;
    for (const auto& h : csv_header) q.push_back(csv(h));
    return q;
  }(), ",") << "\n";
  for (const auto& row : spec.rows) {
    std::vector<std::string> cells = row.labels, csv_cells;
    for (const auto& l : row.labels) csv_cells.push_back(csv(l));
    for (const auto& g : row.groups) {
      const CellResult r = read_cell(g, o);
      const Stat* s[] = {&r.coverage, &r.violations, &r.risk};
      for (int m = 0; m < 3; ++m) {
        if (s[m]->n < r.expected) w.complete = false;
        cells.push_back(ours(*s[m], r.expected) + "<br>(paper " + paper_text(g.paper, m) + ")");
        csv_cells.push_back(s[m]->n ? fixed(s[m]->mean, 4) : "");
        csv_cells.push_back(s[m]->n ? fixed(s[m]->std, 4) : "");
        csv_cells.push_back(std::to_string(s[m]->n));
        if (g.paper) {
          const PaperValue& p = m == 0 ? g.paper->coverage
                                : m == 1 ? g.paper->violations
                                         : g.paper->risk;
          csv_cells.push_back(fixed(p.mean, 2));
          csv_cells.push_back(fixed(p.std, 2));
        } else {
          csv_cells.push_back("");
          csv_cells.push_back("");
        }
      }
    }
    md << "| " << join(cells, " | ") << " |\n";
    cv << join(csv_cells, ",") << "\n";
  }
  // The CSV's seeds column is 0 for a reference row: its std is over test episodes.
  for (const auto& ref : reference_rows(spec)) {
    std::vector<std::string> cells = ref.labels, csv_cells;
    for (const auto& l : ref.labels) csv_cells.push_back(csv(l));
    for (const auto& r : ref.groups) {
      for (const policy::MetricSummary* m : {&r.safe_coverage, &r.violations, &r.true_risk}) {
        cells.push_back(pm(m->mean, m->std));
        for (const auto& v : {fixed(m->mean, 4), fixed(m->std, 4), std::string("0"),
                              std::string(""), std::string("")}) {
          csv_cells.push_back(v);
        }
      }
    }
    md << "| " << join(cells, " | ") << " |\n";
    cv << join(csv_cells, ",") << "\n";
  }
  md << "\n" << frontier_block(spec, o) << write_differences(spec, o);
  semantics::write_file_atomic(o.out + "/table_" + spec.id + ".md", md.str());
  semantics::write_file_atomic(o.out + "/table_" + spec.id + ".csv", cv.str());
  w.markdown = md.str();
  return w;
}

// Tables VII (w_cm) and VIII (w_me): prior, our calibrated tables (mean over seeds), the truth.
Written write_calibration_table(const std::string& id, const ReproduceOptions& o,
                                const ReproducePreset& preset) {
  const bool cm = id == "VII";
  const Tables prior = semantics::tables_from_graph(semantics::load_preset("paper-misspecified"));
  const Tables truth = semantics::tables_from_graph(semantics::load_preset("paper-true"));
  std::vector<Tables> runs;
  for (int seed = 1; seed <= o.seeds; ++seed) {
    const std::string path =
        internal::planned_run(internal::calibration_run(preset, o), seed, o.out).out +
        "/checkpoint/semantics.json";
    if (fs::exists(path)) runs.push_back(semantics::tables_from_graph(semantics::load_graph(path)));
  }
  const auto& rows = cm ? truth.schema.cause_ids : truth.schema.mode_ids;
  const auto& cols = cm ? truth.schema.mode_ids : truth.schema.effect_ids;
  auto entry = [&](const Tables& t, int r, int c) { return cm ? t.w_cm(r, c) : t.w_me(r, c); };

  std::ostringstream md, cv;
  Written w;
  w.complete = static_cast<int>(runs.size()) == o.seeds;
  const std::string what = cm ? "P(M | C)" : "P(E | M)";
  md << "### Table " << id << ": " << (cm ? "cause-to-mode" : "mode-to-effect")
     << " semantics, mis-specified prior and online correction\n\n"
     << "fmea-net trained with the prior `paper-misspecified` (preset `" << preset.name << "`), "
     << "its tables at the end of training, mean ± std over " << runs.size() << " of " << o.seeds
     << " seed(s). **Bold**: entries where the prior differs from the world's truth (the paper's "
     << "calibrated table, which is our `paper-true`). A mis-specified entry counts as corrected "
     << "when ours is closer to the truth than the prior by at least half the prior's error.\n\n";
  if (runs.empty()) {
    md << "missing: no finished fmea-net run\n\n";
    w.complete = false;
  }
  cv << "row,column,prior,ours_mean,ours_std,seeds,paper_calibrated,misspecified,corrected\n";
  auto header = [&](const std::string& title) {
    md << "| " << title << " | " << join(cols, " | ") << " |\n|---|";
    for (std::size_t c = 0; c < cols.size(); ++c) md << "---|";
    md << "\n";
  };
  md << "(a) Prior " << what << "\n\n";
  header(cm ? "Cause" : "Mode");
  for (std::size_t r = 0; r < rows.size(); ++r) {
    md << "| " << rows[r];
    for (std::size_t c = 0; c < cols.size(); ++c) {
      const bool wrong = std::abs(entry(prior, r, c) - entry(truth, r, c)) > 1e-9;
      const std::string v = fixed(entry(prior, r, c));
      md << " | " << (wrong ? "**" + v + "**" : v);
    }
    md << " |\n";
  }
  int misspecified = 0, corrected = 0;
  double largest_drift = 0.0;  // of an entry the prior had right
  md << "\n(b) Calibrated " << what << ", ours (the paper's in parentheses)\n\n";
  header(cm ? "Cause" : "Mode");
  for (std::size_t r = 0; r < rows.size(); ++r) {
    md << "| " << rows[r];
    for (std::size_t c = 0; c < cols.size(); ++c) {
      std::vector<double> values;
      for (const auto& t : runs) values.push_back(entry(t, r, c));
      const Stat s = stat(values);
      const double p = entry(prior, r, c), t = entry(truth, r, c);
      const bool wrong = std::abs(p - t) > 1e-9;
      const bool fixed_entry = s.n > 0 && wrong && std::abs(s.mean - t) <= 0.5 * std::abs(p - t);
      if (wrong) ++misspecified;
      if (fixed_entry) ++corrected;
      if (!wrong && s.n > 0) largest_drift = std::max(largest_drift, std::abs(s.mean - p));
      std::string v = s.n ? pm(s.mean, s.std) : "missing";
      if (wrong) v = "**" + v + "**" + (fixed_entry ? " ✓" : "");
      md << " | " << v << " (" << fixed(t) << ")";
      cv << csv(rows[r]) << "," << csv(cols[c]) << "," << fixed(p, 4) << ","
         << (s.n ? fixed(s.mean, 4) : "") << "," << (s.n ? fixed(s.std, 4) : "") << "," << s.n
         << "," << fixed(t, 4) << "," << (wrong ? 1 : 0) << "," << (fixed_entry ? 1 : 0) << "\n";
    }
    md << " |\n";
  }
  md << "\n" << corrected << " of " << misspecified << " mis-specified entries corrected (✓); "
     << "the largest move of an entry the prior had right: " << fixed(largest_drift, 3) << ".\n\n";
  semantics::write_file_atomic(o.out + "/table_" + id + ".md", md.str());
  semantics::write_file_atomic(o.out + "/table_" + id + ".csv", cv.str());
  w.markdown = md.str();
  return w;
}

// Fig. 2 from Table II's runs (one line per method, mean +- std over seeds), Fig. 1 maps.
std::vector<std::string> write_figures(const Plan& plan, const ReproduceOptions& o) {
  std::vector<std::string> written;
  const auto spec = internal::table_spec("II", plan.preset, o);
  std::vector<Series> curves;
  for (const auto& row : spec.rows) {
    std::vector<std::string> csvs;
    for (int seed = 1; seed <= o.seeds; ++seed) {
      const std::string path =
          internal::planned_run(row.groups.front().train, seed, o.out).out + "/train.csv";
      if (fs::exists(path)) csvs.push_back(path);
    }
    if (!csvs.empty()) {
      curves.push_back(average_runs(row.labels.front(), csvs, "global_step",
                                    "charts/episodic_return", "charts/episodes"));
    }
  }
  if (!curves.empty()) {
    PlotOptions plot;
    plot.title = "Training curves, prior paper-misspecified (mean ± std over " +
                 std::to_string(o.seeds) + " seeds)";
    plot.y_label = "episode return (safe cells covered)";
    plot_series(curves, plot, o.out + "/fig2_training.png");
    written.push_back(o.out + "/fig2_training.png");
  }
  const Tables truth = semantics::tables_from_graph(semantics::load_preset("paper-true"));
  // As the paper's Fig. 1: 20x20 test maps with 3 agents, whatever the preset.
  for (const auto& p : draw_density_maps(o.out, 20, 20, 3, 400, truth, 123)) {
    written.push_back(p);
  }
  return written;
}

std::string machine_text() {
  std::ostringstream o;
  o << std::thread::hardware_concurrency() << " cores";
  std::ifstream cpu("/proc/cpuinfo");
  std::string line;
  while (std::getline(cpu, line)) {
    if (line.rfind("model name", 0) == 0) {
      o << ", " << line.substr(line.find(':') + 2);
      break;
    }
  }
  return o.str();
}

}  // namespace

std::vector<std::string> write_tables(const Plan& plan, const ReproduceOptions& o,
                                      double wall_seconds) {
  std::vector<std::string> incomplete;
  std::ostringstream md;
  md << "# Reproduced tables (`fmeanet reproduce`)\n\n"
     << "Command: `" << (o.command_line.empty() ? "fmeanet reproduce" : o.command_line) << "`\n\n"
     << "Preset `" << plan.preset.name << "`: " << preset_text(plan.preset, o.sets) << "; "
     << o.seeds
     << " seed(s); " << o.jobs << " job(s) at once on " << machine_text() << "; wall time of "
     << "this invocation " << fixed(wall_seconds / 60.0, 1) << " min (runs reused from earlier "
     << "invocations not counted).\n\n"
     << "Σρ is the true severity-weighted risk J_risk of an episode (section II-C), summed "
     << "over the team.\n\n";
  for (const auto& id : plan.tables) {
    const Written w = (id == "VII" || id == "VIII")
                          ? write_calibration_table(id, o, plan.preset)
                          : write_metric_table(internal::table_spec(id, plan.preset, o), o,
                                               plan.preset);
    if (!w.complete) incomplete.push_back(id);
    md << w.markdown;
  }
  if (std::find(plan.tables.begin(), plan.tables.end(), "II") != plan.tables.end()) {
    md << "### Figures\n\n";
    for (const auto& f : write_figures(plan, o)) {
      md << "- `" << fs::path(f).filename().string() << "`\n";
    }
    md << "\n";
  }
  semantics::write_file_atomic(o.out + "/RESULTS.md", md.str());
  return incomplete;
}

}  // namespace fmea::experiments
