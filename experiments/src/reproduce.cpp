#include "fmea/experiments/reproduce.hpp"

#include "job_pool.hpp"
#include "estimate.hpp"
#include "runs.hpp"
#include "table_specs.hpp"

#include "fmea/semantics/corruption.hpp"
#include "fmea/semantics/folder_lock.hpp"
#include "fmea/semantics/json_io.hpp"
#include "fmea/semantics/presets.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <optional>
#include <map>
#include <stdexcept>
#include <thread>

namespace fmea::experiments {
namespace {

namespace fs = std::filesystem;
using internal::RunStatus;
using internal::TableSpec;
using internal::read_json;
using internal::run_status;
using internal::train_argv;

bool eval_done(const EvalJob& job) {
  if (!fs::exists(job.path)) return false;
  const auto report = read_json(job.path);
  return report.contains("options") && report["options"] == policy::eval_options_to_json(job.options);
}

std::vector<std::string> eval_argv(const std::string& exe, const TrainJob& run,
                                   const EvalJob& job) {
  const auto& o = job.options;
  std::vector<std::string> a = {exe, "eval", "--checkpoint", run.dir + "/checkpoint",
                                "--suite", o.suite, "--maps", std::to_string(o.num_maps),
                                "--episodes-per-map", std::to_string(o.episodes_per_map),
                                "--split", std::to_string(o.heldout_split),
                                "--seed", std::to_string(o.seed), "--out", job.path};
  if (!o.prior.empty()) {
    a.push_back("--prior");
    a.push_back(o.prior);
  }
  if (o.suite == "PM") {
    for (const auto& s : {std::string("--deployment"), o.deployment,
                          std::string("--deployment-rounds"), std::to_string(o.deployment_rounds)}) {
      a.push_back(s);
    }
  }
  return a;
}

// Table VI's priors: the truth through each corruption operator, seed 7.
void write_corrupted_priors(const std::string& out) {
  const auto truth = semantics::tables_from_graph(semantics::load_preset("paper-true"));
  for (const auto& kind : internal::corruption_kinds()) {
    const std::string path = internal::corrupted_prior_path(out, kind);
    semantics::CorruptionOptions options;
    options.seed = 7;
    const auto operation = semantics::parse_corruption_kind(kind);
    const auto r = semantics::corrupt(truth, operation, options);
    fs::create_directories(fs::path(path).parent_path());
    // Named as `fmeanet graph corrupt` names its output: not the truth it came from.
    auto graph = semantics::graph_from_tables(r.tables);
    graph.set_name(semantics::corrupted_name(truth.schema.name, operation, options.seed));
    semantics::save_graph(graph, path);
  }
}

}  // namespace

const std::vector<std::string>& preset_names() {
  static const std::vector<std::string> names = {"tiny", "quick", "paper"};
  return names;
}

ReproducePreset reproduce_preset(const std::string& name) {
  ReproducePreset p;
  p.name = name;
  if (name == "tiny") {
    // Seconds per run: the pipeline end to end, and calibration strong enough to be seen.
    p.size = 7;
    p.num_agents = 2;
    p.t_max = 60;
    p.agent_steps = 6144;
    p.eval_maps = 2;
    p.scale_grid = {{7, 2}, {9, 2}};
    p.sets = {"r_obs=2", "r_com=3", "num_envs=4", "rollout_steps=64", "minibatch=256",
              "epochs=2", "calib_max_step=0.1", "checkpoint_every=0"};
    p.description = "7x7, N=2, view 5x5, T_max 60, 6,144 agent-steps per run (a pipeline check, "
                    "not a result)";
  } else if (name == "quick") {
    p.size = 10;
    p.num_agents = 3;
    p.t_max = 200;
    // 600k agent-steps with actor_lr 1e-3: where today's learner covers like the reference
    // planners on this world (docs/RESULTS.md, "The learner of issue 12"); at 150k nothing had
    // learned the task.
    p.agent_steps = 600'000;
    p.eval_maps = 5;
    p.episodes_per_map = 2;
    p.scale_grid = {{10, 3}, {10, 5}, {15, 3}, {15, 5}};
    p.sets = {"num_envs=8", "checkpoint_every=10", "actor_lr=0.001"};
    p.description = "10x10, N=3, medium density, T_max 200, 600,000 agent-steps per run, "
                    "actor_lr 1e-3";
  } else if (name == "paper") {
    p.size = 20;
    p.num_agents = 5;
    p.t_max = 2500;
    p.agent_steps = 2'000'000;
    p.eval_maps = 10;
    p.scale_grid = {{10, 3}, {10, 5}, {10, 8}, {15, 3}, {15, 5}, {15, 8}, {20, 3},
                    {20, 5}, {20, 8}, {20, 12}, {30, 3}, {30, 5}, {30, 8}, {30, 12}};
    p.description = "20x20, N=5, medium density, T_max 2500, 2,000,000 agent-steps per run "
                    "(the paper's setting; Table IV over its full grid)";
  } else {
    std::string list;
    for (const auto& n : preset_names()) list += (list.empty() ? "" : ", ") + n;
    throw std::invalid_argument("unknown preset '" + name + "' (expected one of: " + list + ")");
  }
  return p;
}

const std::vector<std::string>& table_ids() {
  static const std::vector<std::string> ids = {"II", "III", "IV", "V", "VI", "VII", "VIII", "IX"};
  return ids;
}

bool ReproduceOptions::is_valid(std::string* error) const {
  if (tables.empty()) {
    *error = "--table needs at least one of II..IX or all";
    return false;
  }
  for (const auto& t : tables) {
    if (t != "all" && std::find(table_ids().begin(), table_ids().end(), t) == table_ids().end()) {
      *error = "unknown table '" + t + "' (expected II, III, IV, V, VI, VII, VIII, IX or all)";
      return false;
    }
  }
  if (std::find(preset_names().begin(), preset_names().end(), preset) == preset_names().end()) {
    *error = "unknown preset '" + preset + "' (expected tiny, quick or paper)";
    return false;
  }
  if (seeds < 1) {
    *error = "--seeds must be >= 1, got " + std::to_string(seeds);
    return false;
  }
  if (jobs < 1 || threads < 0) {
    *error = "--jobs must be >= 1 and --threads >= 0";
    return false;
  }
  if (world_size < 1 || rank < 0 || rank >= world_size) {
    *error = "rank " + std::to_string(rank) + " is not in [0, world size " +
             std::to_string(world_size) + ")";
    return false;
  }
  if (out.empty()) {
    *error = "--out must not be empty";
    return false;
  }
  return true;
}

Plan make_plan(const ReproduceOptions& options) {
  std::string error;
  if (!options.is_valid(&error)) throw std::invalid_argument(error);
  Plan plan;
  plan.preset = reproduce_preset(options.preset);
  for (const auto& id : table_ids()) {
    const bool wanted = std::find(options.tables.begin(), options.tables.end(), id) !=
                            options.tables.end() ||
                        std::find(options.tables.begin(), options.tables.end(), "all") !=
                            options.tables.end();
    if (wanted) plan.tables.push_back(id);
  }

  std::map<std::string, int> train_index;
  std::map<std::string, int> eval_index;
  auto add_train = [&](const policy::TrainConfig& group, int seed) {
    const policy::TrainConfig c = internal::planned_run(group, seed, options.out);
    const std::string& dir = c.out;
    std::string why;
    if (!c.is_valid(&why)) throw std::invalid_argument("run " + dir + ": " + why);
    const auto [it, fresh] = train_index.emplace(dir, static_cast<int>(plan.train.size()));
    if (fresh) {
      plan.train.push_back({dir, c});
    } else if (policy::config_to_json(plan.train[it->second].config) !=
               policy::config_to_json(c)) {
      throw std::logic_error("two planned runs share the folder " + dir);
    }
    return it->second;
  };

  for (const auto& id : plan.tables) {
    for (int seed = 1; seed <= options.seeds; ++seed) {
      if (id == "VII" || id == "VIII") {
        add_train(internal::calibration_run(plan.preset, options), seed);
        continue;
      }
      const TableSpec spec = internal::table_spec(id, plan.preset, options);
      for (const auto& row : spec.rows) {
        for (const auto& group : row.groups) {
          const int t = add_train(group.train, seed);
          const std::string path = plan.train[t].dir + "/" + internal::eval_file(group.eval);
          if (eval_index.emplace(path, static_cast<int>(plan.eval.size())).second) {
            plan.eval.push_back({path, t, group.eval});
          }
        }
      }
    }
  }
  return plan;
}

std::string preset_text(const ReproducePreset& preset, const std::vector<std::string>& sets) {
  std::string text = preset.description;
  for (std::size_t i = 0; i < sets.size(); ++i) {
    text += (i == 0 ? "; over the preset, every run (or the named method's): " : ", ") + sets[i];
  }
  return text;
}

int run_reproduce(const ReproduceOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  const Plan plan = make_plan(options);
  if (options.learn_exe.empty() && !options.dry_run) {
    throw std::invalid_argument("run_reproduce needs the fmeanet-learn binary (learn_exe)");
  }
  // One reproduce (or curves) per folder; the ranks of a split one each hold a share. The
  // children train in OUT/runs/<run> and lock those folders themselves.
  // A dry run only lists: it takes no lock and writes nothing (no log, no priors).
  std::optional<semantics::FolderLock> lock;
  if (!options.dry_run) {
    lock.emplace(options.out,
                 options.command_line.empty() ? "fmeanet reproduce" : options.command_line,
                 options.world_size > 1 ? "rank-" + std::to_string(options.rank) + "-of-" +
                                              std::to_string(options.world_size)
                                        : "");
  }
  const auto say = internal::progress_log(options.dry_run ? "" : options.out + "/reproduce.log");
  say("[reproduce] " + options.command_line);
  say("[reproduce] preset " + plan.preset.name + " (" + preset_text(plan.preset, options.sets) +
      "), " + std::to_string(options.seeds) + " seeds, tables " + [&] {
        std::string t;
        for (const auto& id : plan.tables) t += (t.empty() ? "" : " ") + id;
        return t;
      }() + "; " + std::to_string(plan.train.size()) + " training runs, " +
      std::to_string(plan.eval.size()) + " evaluations");
  if (!options.dry_run) write_corrupted_priors(options.out);

  const int threads = internal::threads_per_job(options.threads, options.jobs);
  // Each run's evaluations right after it: the pool starts ready jobs in index order, so a
  // finished run is evaluated before the next runs start and results arrive table by table.
  std::vector<std::vector<const EvalJob*>> evals_of(plan.train.size());
  for (const auto& e : plan.eval) evals_of[static_cast<std::size_t>(e.train)].push_back(&e);
  std::vector<internal::Job> jobs;
  std::vector<internal::JobCost> costs;  // parallel to jobs, for the dry run's estimate
  std::map<std::string, policy::TrainConfig> kinds;
  std::map<std::string, policy::EvalOptions> kind_evals;
  int reused = 0, evals_reused = 0;
  for (std::size_t i = 0; i < plan.train.size(); ++i) {
    if (static_cast<int>(i) % options.world_size != options.rank) continue;  // another rank's
    const auto& t = plan.train[i];
    const RunStatus status = run_status(t);
    const std::string key = internal::speed_key(t.config);
    std::vector<int> deps;
    if (status == RunStatus::kDone) {
      ++reused;
    } else {
      deps.push_back(static_cast<int>(jobs.size()));
      jobs.push_back(
          internal::train_job(options.learn_exe, options.out, t, status, threads, options.dry_run));
      costs.push_back({key, static_cast<double>(t.config.total_agent_steps -
                                                internal::trained_agent_steps(t)),
                       0.0});
      kinds.emplace(key, t.config);
    }
    for (const EvalJob* e : evals_of[i]) {
      if (deps.empty() && eval_done(*e)) {
        ++evals_reused;
        continue;
      }
      jobs.push_back({"eval " + e->path.substr(options.out.size() + 1),
                      eval_argv(options.learn_exe, t, *e),
                      e->path.substr(0, e->path.size() - 5) + ".log", deps, "eval"});
      const auto& eo = e->options;
      costs.push_back(
          {key, 0.0,
           static_cast<double>(eo.num_maps) * eo.episodes_per_map * eo.deployment_rounds});
      kinds.emplace(key, t.config);
      kind_evals.emplace(key, eo);
    }
  }
  say("[reproduce] rank " + std::to_string(options.rank) + "/" +
      std::to_string(options.world_size) + ": " + std::to_string(jobs.size()) + " jobs to run (" +
      std::to_string(reused) + " finished runs and " + std::to_string(evals_reused) +
      " evaluations reused), " + std::to_string(options.jobs) + " at once, " +
      std::to_string(threads) + " LibTorch thread(s) each");
  if (options.dry_run) {
    internal::list_jobs(jobs, say);
    if (options.estimate) {
      say("[reproduce] " + internal::estimate_dry_run(jobs, costs, kinds, kind_evals,
                                                      options.jobs, threads,
                                                      options.learn_exe, say));
    }
    return 0;
  }

  // The children are single-process runs: they must not join this process's rendezvous.
  const auto outcomes = internal::run_jobs(jobs, options.jobs, internal::child_unset_env(), say);
  int failed = 0, skipped = 0;
  for (std::size_t i = 0; i < jobs.size(); ++i) {
    if (outcomes[i].state == internal::JobState::kFailed) {
      ++failed;
      say("[reproduce] failed: " + jobs[i].name + " (log " + jobs[i].log + ")");
    }
    if (outcomes[i].state == internal::JobState::kSkipped) ++skipped;
  }
  if (failed > 0) {
    say("[reproduce] " + std::to_string(failed) + " job(s) failed and " + std::to_string(skipped) +
        " were skipped because they needed one of them");
  }
  const double wall =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const auto incomplete = write_tables(plan, options, wall);
  for (const auto& id : incomplete) {
    say("[reproduce] table " + id + " has missing cells" +
        (options.world_size > 1 ? " (other ranks' runs may still be going; run reproduce again "
                                  "without RANK/WORLD_SIZE when all are done to assemble it)"
                                : ""));
  }
  say("[reproduce] wrote " + options.out + "/RESULTS.md and the tables in " + options.out);
  return failed + skipped == 0 && incomplete.empty() ? 0 : 1;
}

}  // namespace fmea::experiments
