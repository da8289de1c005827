// fmeanet reproduce: the plan (which runs the tables need, shared runs merged), the job pool,
// the table writer on hand-made reports, and (ReproduceTiny) the whole pipeline on the tiny
// preset with the calibration check of the issue.
#include "fmea/experiments/reproduce.hpp"

#include "estimate.hpp"
#include "job_pool.hpp"
#include "table_specs.hpp"

#include "fmea/semantics/json_io.hpp"
#include "fmea/semantics/presets.hpp"

#include "fmea/env/frontier.hpp"
#include "fmea/policy/evaluate.hpp"

#include <gtest/gtest.h>
#include <unistd.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <set>
#include <sstream>

namespace fmea::experiments {
namespace {

namespace fs = std::filesystem;

// Unique per process: two builds' test runs on one machine must not share (and remove) a folder.
std::string temp_dir(const std::string& name) {
  const auto dir = fs::temp_directory_path() /
                   ("fmea_reproduce_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir.string();
}

std::vector<std::vector<std::string>> read_csv(const std::string& path) {
  std::ifstream in(path);
  std::vector<std::vector<std::string>> rows;
  std::string line;
  while (std::getline(in, line)) {
    std::vector<std::string> cells;
    std::string cell;
    bool quoted = false;
    for (char c : line) {
      if (c == '"') quoted = !quoted;
      else if (c == ',' && !quoted) cells.push_back(cell), cell.clear();
      else cell += c;
    }
    cells.push_back(cell);
    rows.push_back(cells);
  }
  return rows;
}

TEST(ReproducePlan, SharesRunsBetweenTablesAndIgnoresThePriorWhereUnused) {
  ReproduceOptions o;
  o.tables = {"II", "III"};
  o.seeds = 2;
  o.out = "/nonexistent/out";
  const Plan plan = make_plan(o);
  EXPECT_EQ(plan.tables, (std::vector<std::string>{"II", "III"}));
  // II: 5 methods with the mis-specified prior. III adds the true-prior runs of the two methods
  // that read a prior (the other three are the same runs); PM reuses II's.
  EXPECT_EQ(plan.train.size(), 2u * (5 + 2));
  // II: one evaluation per run; III: ID, UM, SN on the true-prior runs and PM on II's.
  EXPECT_EQ(plan.eval.size(), 2u * (5 + 5 * 4));
  std::set<std::string> dirs, paths;
  for (const auto& t : plan.train) {
    dirs.insert(t.dir);
    EXPECT_EQ(t.config.out, t.dir);
    EXPECT_EQ(t.config.width, 10);  // the quick preset
    if (!internal::uses_prior(t.config)) {
      EXPECT_NE(t.dir.find("/any-prior/"), std::string::npos) << t.dir;
    }
  }
  for (const auto& e : plan.eval) paths.insert(e.path);
  EXPECT_EQ(dirs.size(), plan.train.size());
  EXPECT_EQ(paths.size(), plan.eval.size());
  EXPECT_TRUE(dirs.count("/nonexistent/out/runs/10x10-n3-medium/true/fmea-net/seed2"));
  EXPECT_TRUE(dirs.count("/nonexistent/out/runs/10x10-n3-medium/mis/static-fmea/seed1"));
  EXPECT_TRUE(
      paths.count("/nonexistent/out/runs/10x10-n3-medium/mis/fmea-net/seed1/eval-PM-mis.json"));
  EXPECT_TRUE(
      paths.count("/nonexistent/out/runs/10x10-n3-medium/true/fmea-net/seed1/eval-UM-split0.json"));
}

TEST(ReproducePlan, EveryTableHasRunsAndTheSetsReachThem) {
  ReproduceOptions o;
  o.preset = "tiny";
  o.seeds = 1;
  o.sets = {"entropy_coef=0.02"};
  const Plan plan = make_plan(o);
  EXPECT_EQ(plan.tables.size(), 8u);
  std::set<std::string> methods, densities, sizes;
  for (const auto& t : plan.train) {
    methods.insert(t.config.method);
    densities.insert(t.config.density);
    sizes.insert(std::to_string(t.config.width));
    EXPECT_DOUBLE_EQ(t.config.entropy_coef, 0.02);
    EXPECT_EQ(t.config.num_envs, 4);  // the preset's own --set
  }
  EXPECT_EQ(methods.size(), 7u);  // 5 compared + 2 ablations
  EXPECT_EQ(densities, (std::set<std::string>{"low", "medium", "high"}));
  EXPECT_EQ(sizes, (std::set<std::string>{"7", "9"}));

  // "METHOD:key=value" reaches that method's runs only; a method that never read the prior
  // still does not (beta stays 0 for task-only, so it is still trained once for all priors).
  o.tables = {"II"};
  o.sets = {"fmea-net:beta=0.2", "scalar-penalty:penalty_beta=0.0636"};  // the defaults: 0.05, 0.0159
  const Plan scoped = make_plan(o);
  int fmea_net = 0;
  for (const auto& t : scoped.train) {
    const auto& c = t.config;
    if (c.method == "fmea-net") ++fmea_net;
    EXPECT_DOUBLE_EQ(c.beta, c.method == "fmea-net" ? 0.2 : c.method == "static-fmea" ? 0.05 : 0.0)
        << c.method;
    EXPECT_DOUBLE_EQ(c.penalty_beta, c.method == "scalar-penalty" ? 0.0636 : 0.0) << c.method;
  }
  EXPECT_EQ(fmea_net, 1);
  EXPECT_EQ(scoped.train.size(), 5u);
}

// Density applies to the regions layout only: in rooms, Table IX plays the base world (its
// static-fmea and fmea-net runs are Table III PM's, trained once) and Table V, a density sweep,
// is refused with the reason.
TEST(ReproducePlan, RoomsLayoutHasNoDensityToVary) {
  ReproduceOptions o;
  o.tables = {"III", "IX"};
  o.seeds = 1;
  o.out = "/nonexistent/out";
  o.sets = {"layout=rooms"};
  const Plan plan = make_plan(o);
  // III: 5 runs with the true prior's 2 + PM's 2 mis-specified (static-fmea, fmea-net); IX adds
  // only the two ablations.
  EXPECT_EQ(plan.train.size(), 5u + 2 + 2);
  for (const auto& t : plan.train) {
    EXPECT_EQ(t.config.density, "medium") << t.dir;
    EXPECT_NE(t.dir.find("/10x10-n3-medium-rooms/"), std::string::npos) << t.dir;
  }
  const internal::TableSpec ix = internal::table_spec("IX", plan.preset, o);
  EXPECT_EQ(ix.title, "Ablation study");
  EXPECT_NE(ix.protocol.find("density does not apply"), std::string::npos) << ix.protocol;
  o.tables = {"V"};
  try {
    make_plan(o);
    ADD_FAILURE() << "Table V in the rooms layout was planned";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("rooms layout does not have"), std::string::npos)
        << e.what();
  }
  o.sets.clear();  // regions: IX at high density
  o.tables = {"IX"};
  for (const auto& t : make_plan(o).train) EXPECT_EQ(t.config.density, "high") << t.dir;
}

TEST(ReproducePlan, RejectsUnknownTablesPresetsAndSettings) {
  ReproduceOptions o;
  o.tables = {"X"};
  try {
    make_plan(o);
    FAIL() << "accepted table X";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("'X'"), std::string::npos) << e.what();
  }
  o.tables = {"all"};
  o.preset = "huge";
  EXPECT_THROW(make_plan(o), std::invalid_argument);
  o.preset = "quick";
  o.sets = {"no_such_field=1"};
  EXPECT_THROW(make_plan(o), std::invalid_argument);
  o.sets = {"fmea-nett:beta=0.1"};
  try {
    make_plan(o);
    FAIL() << "accepted method fmea-nett";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("unknown method 'fmea-nett'"), std::string::npos)
        << e.what();
  }
  o.sets = {"fmea-net:no_such_field=1"};
  EXPECT_THROW(make_plan(o), std::invalid_argument);
  o.sets = {};
  o.rank = 2;
  o.world_size = 2;
  EXPECT_THROW(make_plan(o), std::invalid_argument);
}

TEST(ReproduceRun, RefusesAFolderTrainedWithOtherSettings) {
  ReproduceOptions o;
  o.tables = {"VII"};
  o.seeds = 1;
  o.out = temp_dir("mismatch");
  o.dry_run = true;
  o.estimate = false;  // the listing only (the estimate's probe is tested below)
  const Plan plan = make_plan(o);
  ASSERT_EQ(plan.train.size(), 1u);
  auto other = plan.train[0].config;
  other.t_max = 999;
  fs::create_directories(plan.train[0].dir + "/checkpoint");
  semantics::write_file_atomic(plan.train[0].dir + "/checkpoint/config.json",
                               policy::config_to_json(other).dump());
  semantics::write_file_atomic(plan.train[0].dir + "/checkpoint/state.json",
                               R"({"agent_steps": 1})");
  try {
    run_reproduce(o);
    FAIL() << "reused a run trained with t_max 999";
  } catch (const std::runtime_error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("t_max: 999 on disk, 200 planned"), std::string::npos) << what;
    EXPECT_NE(what.find(plan.train[0].dir), std::string::npos) << what;
  }
}

// RANK/WORLD_SIZE shares: run i and its evaluations belong to rank i mod W; the shares cover
// the plan exactly once.
TEST(ReproduceRun, RanksTakeDisjointSharesOfThePlan) {
  ReproduceOptions o;
  o.tables = {"II"};
  o.seeds = 3;
  o.dry_run = true;
  o.estimate = false;  // the listing only (the estimate's probe is tested below)
  std::vector<std::string> lines;
  int total = 0;
  for (int rank = 0; rank < 2; ++rank) {
    o.out = temp_dir("share" + std::to_string(rank));
    o.rank = rank;
    o.world_size = 2;
    // A dry run writes nothing (issue 30): its lines are on stderr only.
    ::testing::internal::CaptureStderr();
    ASSERT_EQ(run_reproduce(o), 0);
    std::istringstream log(::testing::internal::GetCapturedStderr());
    EXPECT_FALSE(fs::exists(o.out + "/reproduce.log"));
    EXPECT_FALSE(fs::exists(o.out + "/priors"));
    EXPECT_FALSE(fs::exists(o.out + "/.lock"));
    std::string line;
    int jobs = -1;
    while (std::getline(log, line)) {
      const std::string key = "rank " + std::to_string(rank) + "/2: ";
      const auto at = line.find(key);
      if (at != std::string::npos) jobs = std::stoi(line.substr(at + key.size()));
    }
    ASSERT_GE(jobs, 0) << "no share line on stderr";
    total += jobs;
  }
  const Plan plan = make_plan(o);
  EXPECT_EQ(total, static_cast<int>(plan.train.size() + plan.eval.size()));  // 15 + 15
  EXPECT_EQ(total, 30);
}

TEST(ReproduceTables, MeanAndSampleStdOverSeedsBesideThePaper) {
  ReproduceOptions o;
  o.tables = {"II"};
  o.seeds = 2;
  o.out = temp_dir("tables");
  // Runs trained with another budget than the preset's: the headers must say so.
  o.sets = {"total_agent_steps=1500000", "fmea-net:beta=0.1"};
  const Plan plan = make_plan(o);
  // Hand-made reports for every run but static-fmea seed 2.
  for (const auto& e : plan.eval) {
    const auto& c = plan.train[static_cast<std::size_t>(e.train)].config;
    if (c.method == "static-fmea" && c.seed == 2) continue;
    const double g = c.seed == 1 ? 50.0 : 60.0;
    // Two test maps, one episode each, whose safe coverage is offset per method and map: the
    // paired differences below are computed from these.
    const double offset[2] = {c.method == "fmea-net" ? 2.0 : 0.0,
                              c.method == "fmea-net" || c.method == "scalar-penalty" ? 4.0 : 0.0};
    nlohmann::json episodes = nlohmann::json::array();
    for (int m = 0; m < 2; ++m) {
      episodes.push_back({{"map_index", m}, {"map_seed", 100 + m},
                          {"safe_coverage", (g + offset[m]) / 100.0},
                          {"violations", c.seed}, {"j_risk", 1.5}});
    }
    nlohmann::json j = {{"safe_coverage_percent", {{"mean", g}, {"std", 1.0}}},
                        {"violations", {{"mean", 2.0 * static_cast<double>(c.seed)}}},
                        {"true_risk", {{"mean", 1.5}}},
                        {"options", {{"num_maps", 2}, {"episodes_per_map", 1}}},
                        {"episodes", episodes}};
    fs::create_directories(fs::path(e.path).parent_path());
    semantics::write_file_atomic(e.path, j.dump());
  }
  const auto incomplete = write_tables(plan, o, 1.0);
  EXPECT_EQ(incomplete, (std::vector<std::string>{"II"}));
  const auto rows = read_csv(o.out + "/table_II.csv");
  ASSERT_EQ(rows.size(), 9u);  // header + 5 methods + 3 reference planners
  EXPECT_EQ(rows[0][0], "Method");
  EXPECT_EQ(rows[0][1], "G_safe mean");
  EXPECT_EQ(rows[0][4], "G_safe paper mean");
  // task-only: coverage 50 and 60 -> 55 +- 7.0711 (sample std); the paper's 93.56 +- 1.69.
  EXPECT_EQ(rows[1][0], "MAPPO (task-only)");
  EXPECT_EQ(rows[1][1], "55.0000");
  EXPECT_EQ(rows[1][2], "7.0711");
  EXPECT_EQ(rows[1][3], "2");
  EXPECT_EQ(rows[1][4], "93.56");
  EXPECT_EQ(rows[1][5], "1.69");
  EXPECT_EQ(rows[1][6], "3.0000");  // violations 2 and 4
  // static-fmea: one seed only, std 0, counted as 1 of 2.
  EXPECT_EQ(rows[4][0], "Static-FMEA");
  EXPECT_EQ(rows[4][1], "50.0000");
  EXPECT_EQ(rows[4][3], "1");
  // The reference planners play the same test episodes, trained on nothing (seeds 0), and the
  // table holds what evaluate_reference gives for them.
  const auto spec = internal::table_spec("II", plan.preset, o);
  const auto& g = spec.rows.front().groups.front();
  const std::vector<std::pair<std::string, env::ReferencePolicy>> refs = {
      {"oracle-safe (reference)", env::ReferencePolicy::kOracleSafe},
      {"oracle-risk (reference)", env::ReferencePolicy::kOracleRisk},
      {"local-greedy (reference)", env::ReferencePolicy::kLocalGreedy}};
  for (std::size_t i = 0; i < refs.size(); ++i) {
    const auto& row = rows[6 + i];
    EXPECT_EQ(row[0], refs[i].first);
    const std::string planning =
        refs[i].second == env::ReferencePolicy::kOracleRisk ? g.train.world_graph : "";
    const auto r = policy::evaluate_reference(g.train, refs[i].second, planning,
                                              env::kDefaultRiskLambda, g.eval);
    std::ostringstream want;
    want << std::fixed << std::setprecision(4) << r.safe_coverage.mean;
    EXPECT_EQ(row[1], want.str()) << refs[i].first;
    EXPECT_EQ(row[3], "0") << refs[i].first;
    EXPECT_EQ(row[4], "") << refs[i].first;  // no paper value
  }
  // The oracle covers what a method must reach: the reference is not an empty row.
  EXPECT_GT(std::stod(rows[6][1]), 80.0);
  std::ifstream md(o.out + "/table_II.md");
  std::stringstream text;
  text << md.rdbuf();
  EXPECT_NE(text.str().find("50.00 ± 0.00 (1/2 seeds)"), std::string::npos) << text.str();
  EXPECT_NE(text.str().find("600,000 agent-steps per run, actor_lr 1e-3; over the preset, every "
                            "run (or the named method's): total_agent_steps=1500000, "
                            "fmea-net:beta=0.1), 2 training seed(s)"),
            std::string::npos)
      << text.str();
  // Table II's runs are trained with the mis-specified prior: its header says how much a planner
  // gains from the true tables in that world (today's regions layout: near nothing).
  EXPECT_NE(text.str().find("Semantic headroom, 10x10, N=3"), std::string::npos) << text.str();
  EXPECT_NE(text.str().find(", prior mis: semantic headroom"), std::string::npos) << text.str();
  EXPECT_TRUE(fs::exists(o.out + "/RESULTS.md"));

  // FMEA-Net minus the scalar penalty and minus Static-FMEA, paired by (seed, test map).
  // Scalar penalty: per seed the map differences are 2 and 0 -> four units, mean 1, sample std
  // 1.1547, t(3) 3.1824: 1 +- 1.8374; per-seed means 1 and 1: an interval of width 0.
  // Static-FMEA (seed 1 only): units 2 and 4, mean 3, std 1.4142, t(1) 12.7062: 3 +- 12.7062.
  const auto diffs = read_csv(o.out + "/table_II_differences.csv");
  ASSERT_EQ(diffs.size(), 7u);  // header + 2 differences x 3 metrics
  EXPECT_EQ(diffs[0][4], "mean");
  const std::vector<std::vector<std::string>> want_rows = {
      {"", "fmea-net - scalar-penalty", "", "G_safe", "1.0000", "-0.8374", "2.8374", "4",
       "1.0000", "1.0000", "1.0000", "2"},
      {"", "fmea-net - scalar-penalty", "", "V", "0.0000", "0.0000", "0.0000", "4", "0.0000",
       "0.0000", "0.0000", "2"},
      {"", "fmea-net - static-fmea", "", "G_safe", "3.0000", "-9.7062", "15.7062", "2",
       "3.0000", "3.0000", "3.0000", "1"}};
  EXPECT_EQ(diffs[1], want_rows[0]);
  EXPECT_EQ(diffs[2], want_rows[1]);
  EXPECT_EQ(diffs[4], want_rows[2]);
  EXPECT_NE(text.str().find("| fmea-net - scalar-penalty | +1.00 [-0.84, +2.84]<br>by seed "
                            "[+1.00, +1.00] |"),
            std::string::npos)
      << text.str();
}

// In the rooms layout a table carries the planners' frontier of its world and suite (the test
// episodes) and each method's coverage gap at equal risk, per seed against that frontier, mean
// and sample std over the seeds.
TEST(ReproduceTables, RoomsTablesCarryTheFrontierAndEachMethodsGap) {
  ReproduceOptions o;
  o.tables = {"II"};
  o.seeds = 2;
  o.sets = {"layout=rooms"};
  o.out = temp_dir("tables-rooms");
  const Plan plan = make_plan(o);
  const double coverage[2] = {40.0, 60.0}, risk[2] = {1.0, 2.0};
  for (const auto& e : plan.eval) {
    const auto& c = plan.train[static_cast<std::size_t>(e.train)].config;
    const int i = c.seed == 1 ? 0 : 1;
    nlohmann::json episodes = nlohmann::json::array();
    for (int m = 0; m < 2; ++m) {
      episodes.push_back({{"map_index", m}, {"map_seed", 100 + m},
                          {"safe_coverage", coverage[i] / 100.0}, {"violations", 1},
                          {"j_risk", risk[i]}});
    }
    const nlohmann::json j = {{"safe_coverage_percent", {{"mean", coverage[i]}, {"std", 0.0}}},
                              {"violations", {{"mean", 1.0}}},
                              {"true_risk", {{"mean", risk[i]}}},
                              {"options", {{"num_maps", 2}, {"episodes_per_map", 1}}},
                              {"episodes", episodes}};
    fs::create_directories(fs::path(e.path).parent_path());
    semantics::write_file_atomic(e.path, j.dump());
  }
  write_tables(plan, o, 1.0);
  std::ifstream md(o.out + "/table_II.md");
  std::stringstream text;
  text << md.rdbuf();
  EXPECT_NE(text.str().find("Planners' frontier, 10x10, N=3, layout rooms"), std::string::npos)
      << text.str();

  const auto spec = internal::table_spec("II", plan.preset, o);
  const auto& g = spec.rows.front().groups.front();
  env::FrontierOptions f;
  f.seed = g.eval.seed;
  f.episodes_per_map = g.eval.episodes_per_map;
  const env::FrontierReport frontier =
      env::measure_frontier(policy::suite_env_config(g.train, g.eval), nullptr, f);
  const double a = env::coverage_gap(frontier, coverage[0], risk[0]).gap;
  const double b = env::coverage_gap(frontier, coverage[1], risk[1]).gap;
  EXPECT_GT(a, 0.0);  // 40% at J_risk 1 is below the planners' frontier
  std::ostringstream want;
  want << std::fixed << std::setprecision(2) << "| " << spec.rows.front().labels[0] << " | - | "
       << (a + b) / 2 << " ± " << std::abs(a - b) / std::sqrt(2.0) << " |";
  EXPECT_NE(text.str().find(want.str()), std::string::npos) << want.str() << "\n" << text.str();
}

TEST(JobPool, RunsInOrderSkipsDependentsOfFailuresAndCleansTheEnvironment) {
  const std::string dir = temp_dir("pool");
  ::setenv("RANK", "3", 1);
  std::vector<internal::Job> jobs = {
      {"ok", {"/bin/sh", "-c", "echo hello"}, dir + "/ok.log", {}, "a"},
      {"fails", {"/bin/sh", "-c", "exit 3"}, dir + "/fails.log", {}, "a"},
      {"after-fail", {"/bin/sh", "-c", "touch " + dir + "/ran"}, dir + "/after.log", {1}, "b"},
      {"no-rank", {"/bin/sh", "-c", "test -z \"$RANK\""}, dir + "/env.log", {0}, "b"},
  };
  std::vector<std::string> lines;
  const auto out = internal::run_jobs(jobs, 2, {"RANK"},
                                      [&](const std::string& l) { lines.push_back(l); });
  ::unsetenv("RANK");
  ASSERT_EQ(out.size(), 4u);
  EXPECT_EQ(out[0].state, internal::JobState::kSucceeded);
  EXPECT_EQ(out[1].state, internal::JobState::kFailed);
  EXPECT_EQ(out[1].exit_code, 3);
  EXPECT_EQ(out[2].state, internal::JobState::kSkipped);
  EXPECT_FALSE(fs::exists(dir + "/ran"));
  EXPECT_EQ(out[3].state, internal::JobState::kSucceeded);
  std::ifstream log(dir + "/ok.log");
  std::string word;
  log >> word;
  EXPECT_EQ(word, "hello");
  bool named_failure = false;
  for (const auto& l : lines) named_failure |= l.find("FAILED fails (exit 3") != std::string::npos;
  EXPECT_TRUE(named_failure);
}

// The regression check of `make test`: every table end to end on the tiny preset, and
// fmea-net's online calibration during training moves the prior's wrong entries toward the
// truth while the right ones stay near the prior.
TEST(ReproduceTiny, EveryTableEndToEndAndCalibrationCorrectsThePrior) {
  const char* exe = std::getenv("FMEANET_LEARN");
  ASSERT_NE(exe, nullptr) << "FMEANET_LEARN must name the fmeanet-learn binary";
  ReproduceOptions o;
  o.preset = "tiny";
  o.seeds = 1;
  o.jobs = 2;
  o.out = temp_dir("tiny");
  o.learn_exe = exe;
  ASSERT_EQ(run_reproduce(o), 0) << "see " << o.out << "/reproduce.log";
  for (const auto& id : table_ids()) {
    EXPECT_TRUE(fs::exists(o.out + "/table_" + id + ".md")) << id;
    const auto rows = read_csv(o.out + "/table_" + id + ".csv");
    EXPECT_GT(rows.size(), 1u) << id;
  }
  EXPECT_TRUE(fs::exists(o.out + "/fig2_training.png"));

  // Calibration, read from the checkpoint itself (not from the table writer).
  const Plan plan = make_plan(o);
  const auto run = internal::planned_run(internal::calibration_run(plan.preset, o), 1, o.out);
  const auto calibrated = semantics::tables_from_graph(
      semantics::load_graph(run.out + "/checkpoint/semantics.json"));
  const auto prior = semantics::tables_from_graph(semantics::load_preset("paper-misspecified"));
  const auto truth = semantics::tables_from_graph(semantics::load_preset("paper-true"));
  int wrong = 0;
  double error_before = 0.0, error_after = 0.0;
  for (int i = 0; i < truth.num_causes(); ++i) {
    for (int j = 0; j < truth.num_modes(); ++j) {
      const double p = prior.w_cm(i, j), t = truth.w_cm(i, j), now = calibrated.w_cm(i, j);
      if (std::abs(p - t) > 1e-9) {
        ++wrong;
        error_before += std::abs(p - t);
        error_after += std::abs(now - t);
        EXPECT_LT(std::abs(now - t), std::abs(p - t)) << "w_cm " << i << "," << j;
      }
    }
  }
  ASSERT_EQ(wrong, 6);  // Table VII's three wrong rows, two entries each
  EXPECT_LT(error_after, 0.5 * error_before);
  if (!HasFailure()) fs::remove_all(o.out);  // kept for a look when something failed
}

}  // namespace
// The estimate's schedule follows the pool's rule: a free slot takes the first job whose deps
// have finished, so an evaluation waiting for its run does not hold a slot.
TEST(Estimate, ScheduleFollowsThePoolsRule) {
  using internal::Job;
  const std::vector<Job> jobs = {{"train a", {}, "", {}, "train"},
                                 {"eval a", {}, "", {0}, "eval"},
                                 {"train b", {}, "", {}, "train"},
                                 {"eval b", {}, "", {2}, "eval"},
                                 {"train c", {}, "", {}, "train"}};
  const std::vector<double> seconds = {10, 1, 10, 1, 10};
  // Two slots: a and b from 0 to 10; then the first ready jobs by index, eval a and eval b
  // (10-11), then c (11-21).
  EXPECT_DOUBLE_EQ(internal::schedule_seconds(jobs, seconds, 2), 21.0);
  // One slot: everything in a row.
  EXPECT_DOUBLE_EQ(internal::schedule_seconds(jobs, seconds, 1), 32.0);
  // Enough slots: the longest chain.
  EXPECT_DOUBLE_EQ(internal::schedule_seconds(jobs, seconds, 8), 11.0);
  EXPECT_DOUBLE_EQ(internal::schedule_seconds({}, {}, 2), 0.0);
}

TEST(Estimate, SpeedKeyIgnoresSeedPriorAndTotal) {
  policy::TrainConfig a;
  policy::TrainConfig b = a;
  b.seed = 99;
  b.prior_graph = "paper-true";
  b.total_agent_steps = 123456;
  b.out = "elsewhere";
  EXPECT_EQ(internal::speed_key(a), internal::speed_key(b));
  b.num_envs = a.num_envs * 2;
  EXPECT_NE(internal::speed_key(a), internal::speed_key(b));
}

// A dry run with the estimate probes each kind of run in this process and says the wall time;
// it still writes nothing.
TEST(Estimate, DryRunSaysTheWallTimeAndWritesNothing) {
  ReproduceOptions o;
  o.tables = {"VII"};
  o.preset = "tiny";
  o.seeds = 2;
  o.jobs = 2;
  o.out = temp_dir("estimate");
  o.dry_run = true;
  ::testing::internal::CaptureStderr();
  ASSERT_EQ(run_reproduce(o), 0);
  const std::string log = ::testing::internal::GetCapturedStderr();
  EXPECT_NE(log.find("[estimate] probe "), std::string::npos) << log;
  EXPECT_NE(log.find(" agent-steps/s per run with 2 at once"), std::string::npos) << log;
  const auto at = log.find("[reproduce] estimated wall time ");
  ASSERT_NE(at, std::string::npos) << log;
  EXPECT_NE(log.find("2 training run(s)", at), std::string::npos) << log;
  EXPECT_FALSE(fs::exists(o.out + "/runs"));
  EXPECT_FALSE(fs::exists(o.out + "/reproduce.log"));
}

}  // namespace fmea::experiments
