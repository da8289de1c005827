#include "fmea/experiments/curves.hpp"

#include "fmea/experiments/figures.hpp"
#include "fmea/experiments/reproduce.hpp"

#include "job_pool.hpp"
#include "estimate.hpp"
#include "runs.hpp"
#include "table_specs.hpp"

#include "fmea/policy/evaluate.hpp"
#include "fmea/semantics/folder_lock.hpp"
#include "fmea/semantics/json_io.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <optional>
#include <iomanip>
#include <sstream>
#include <stdexcept>

namespace fmea::experiments {
namespace {

namespace fs = std::filesystem;

std::string fixed(double x, int digits = 2) {
  std::ostringstream o;
  o << std::fixed << std::setprecision(digits) << x;
  return o.str();
}

// The options reproduce's planner reads (preset, --set, --out) for base_config / planned_run.
ReproduceOptions plan_options(const CurvesOptions& o) {
  ReproduceOptions r;
  r.preset = o.preset;
  r.seeds = o.seeds;
  r.out = o.out;
  r.sets = o.sets;
  return r;
}

// Trailing mean over `window` points of a series' mean and std (the first points average what
// there is).
Series smoothed(Series s, int window) {
  if (window <= 1) return s;
  auto trail = [window](const std::vector<double>& v) {
    std::vector<double> r(v.size());
    double sum = 0.0;
    for (std::size_t i = 0; i < v.size(); ++i) {
      sum += v[i];
      if (i >= static_cast<std::size_t>(window)) sum -= v[i - window];
      r[i] = sum / static_cast<double>(std::min<std::size_t>(i + 1, window));
    }
    return r;
  };
  s.mean = trail(s.mean);
  if (!s.std.empty()) s.std = trail(s.std);
  return s;
}

Series scaled(Series s, double factor) {
  for (double& v : s.mean) v *= factor;
  for (double& v : s.std) v *= factor;
  return s;
}

// A flat line over [x0, x1] for a reference policy.
Series flat(const std::string& name, double value, double x0, double x1) {
  return {name, {x0, x1}, {value, value}, {}};
}

struct Reference {
  std::string name;
  policy::EvalResult result;
};

}  // namespace

bool CurvesOptions::is_valid(std::string* error) const {
  const auto& presets = preset_names();
  if (std::find(presets.begin(), presets.end(), preset) == presets.end()) {
    *error = "unknown preset '" + preset + "' (expected tiny, quick or paper)";
    return false;
  }
  if (methods.empty()) {
    *error = "--methods needs at least one method";
    return false;
  }
  for (const auto& m : methods) {
    const auto& known = policy::method_names();
    if (std::find(known.begin(), known.end(), m) == known.end()) {
      std::string list;
      for (const auto& k : known) list += (list.empty() ? "" : ", ") + k;
      *error = "unknown method '" + m + "' (expected one of: " + list + ")";
      return false;
    }
  }
  if (seeds < 1) {
    *error = "--seeds must be >= 1, got " + std::to_string(seeds);
    return false;
  }
  if (jobs < 1 || threads < 0) {
    *error = "--jobs must be >= 1 and --threads >= 0";
    return false;
  }
  if (reference_maps < 0) {
    *error = "--reference-maps must be >= 0 (0 = the preset's eval maps), got " +
             std::to_string(reference_maps);
    return false;
  }
  if (!std::isfinite(lambda) || lambda < 0) {
    *error = "--lambda must be a finite number >= 0, got " + std::to_string(lambda);
    return false;
  }
  if (smooth < 1) {
    *error = "--smooth must be >= 1 (1 = no smoothing), got " + std::to_string(smooth);
    return false;
  }
  if (out.empty()) {
    *error = "--out must not be empty";
    return false;
  }
  return true;
}

int run_curves(const CurvesOptions& o) {
  std::string error;
  if (!o.is_valid(&error)) throw std::invalid_argument(error);
  if (o.learn_exe.empty() && !o.dry_run) {
    throw std::invalid_argument("run_curves needs the fmeanet-learn binary (learn_exe)");
  }
  const ReproducePreset preset = reproduce_preset(o.preset);
  const ReproduceOptions ro = plan_options(o);
  std::vector<std::vector<TrainJob>> runs;  // per method, per seed
  for (const auto& m : o.methods) {
    runs.emplace_back();
    for (int seed = 1; seed <= o.seeds; ++seed) {
      const auto c = internal::planned_run(internal::base_config(m, preset, ro), seed, o.out);
      std::string why;
      if (!c.is_valid(&why)) throw std::invalid_argument("run " + c.out + ": " + why);
      runs.back().push_back({c.out, c});
    }
  }

  // One curves (or reproduce) per folder; the children lock their runs' folders themselves.
  // A dry run only lists: it takes no lock and writes no log.
  std::optional<semantics::FolderLock> lock;
  if (!o.dry_run) lock.emplace(o.out, o.command_line.empty() ? "fmeanet curves" : o.command_line);
  const auto say = internal::progress_log(o.dry_run ? "" : o.out + "/curves.log");
  say("[curves] " + o.command_line);
  const int threads = internal::threads_per_job(o.threads, o.jobs);
  std::vector<internal::Job> jobs;
  std::vector<internal::JobCost> costs;  // parallel to jobs, for the dry run's estimate
  std::map<std::string, policy::TrainConfig> kinds;
  int reused = 0;
  for (const auto& method_runs : runs) {
    for (const auto& t : method_runs) {
      const auto status = internal::run_status(t);
      if (status == internal::RunStatus::kDone) {
        ++reused;
        continue;
      }
      jobs.push_back(internal::train_job(o.learn_exe, o.out, t, status, threads, o.dry_run));
      const std::string key = internal::speed_key(t.config);
      costs.push_back({key, static_cast<double>(t.config.total_agent_steps -
                                                internal::trained_agent_steps(t)),
                       0.0});
      kinds.emplace(key, t.config);
    }
  }
  say("[curves] preset " + preset.name + " (" + preset_text(preset, o.sets) + "), " +
      std::to_string(o.methods.size()) + " method(s) x " + std::to_string(o.seeds) +
      " seed(s): " + std::to_string(jobs.size()) + " run(s) to train (" + std::to_string(reused) +
      " finished reused), " + std::to_string(o.jobs) + " at once, " + std::to_string(threads) +
      " LibTorch thread(s) each");
  if (o.dry_run) {
    internal::list_jobs(jobs, say);
    if (o.estimate) {
      say("[curves] " + internal::estimate_dry_run(jobs, costs, kinds, {}, o.jobs, threads,
                                                 o.learn_exe, say) +
          "; the reference planners' episodes after training are left out");
    }
    return 0;
  }
  const auto outcomes = internal::run_jobs(jobs, o.jobs, internal::child_unset_env(), say);
  int failed = 0;
  for (std::size_t i = 0; i < jobs.size(); ++i) {
    if (outcomes[i].state != internal::JobState::kSucceeded) {
      ++failed;
      say("[curves] failed: " + jobs[i].name + " (log " + jobs[i].log + ")");
    }
  }

  // The curves of the methods whose seeds all finished.
  std::vector<Series> coverage, violations;
  double x_max = 0.0;
  std::ostringstream csv;
  csv << "method,agent_steps,seeds,safe_coverage_percent_mean,safe_coverage_percent_std,"
         "violations_mean,violations_std\n";
  std::ostringstream finals;
  std::size_t drawn = 0;  // methods with all seeds finished
  for (std::size_t m = 0; m < o.methods.size(); ++m) {
    std::vector<std::string> csvs;
    for (const auto& t : runs[m]) {
      if (internal::run_status(t) == internal::RunStatus::kDone) {
        csvs.push_back(t.dir + "/train.csv");
      }
    }
    if (static_cast<int>(csvs.size()) < o.seeds) {
      say("[curves] " + o.methods[m] + ": " + std::to_string(csvs.size()) + " of " +
          std::to_string(o.seeds) + " runs finished; left out of the figures");
      continue;
    }
    const Series g = smoothed(scaled(average_runs(o.methods[m], csvs, "agent_steps",
                                                  "charts/safe_coverage", "charts/episodes"),
                                     100.0),
                              o.smooth);
    const Series v = smoothed(average_runs(o.methods[m], csvs, "agent_steps",
                                           "charts/violations", "charts/episodes"),
                              o.smooth);
    for (std::size_t i = 0; i < g.x.size(); ++i) {
      csv << o.methods[m] << "," << static_cast<long long>(g.x[i]) << "," << csvs.size() << ","
          << fixed(g.mean[i], 3) << "," << fixed(g.std[i], 3) << "," << fixed(v.mean[i], 3)
          << "," << fixed(v.std[i], 3) << "\n";
    }
    if (!g.x.empty()) {
      x_max = std::max(x_max, g.x.back());
      finals << "| " << o.methods[m] << " | " << static_cast<long long>(g.x.back()) << " | "
             << fixed(g.mean.back()) << " ± " << fixed(g.std.back()) << " | "
             << fixed(v.mean.back()) << " ± " << fixed(v.std.back()) << " |\n";
    }
    coverage.push_back(g);
    violations.push_back(v);
    ++drawn;
  }
  semantics::write_file_atomic(o.out + "/curves.csv", csv.str());

  // The reference planners on the ID suite of the same world (the first run's config).
  policy::EvalOptions eo;
  eo.suite = "ID";
  eo.num_maps = o.reference_maps > 0 ? o.reference_maps : preset.eval_maps;
  eo.episodes_per_map = preset.episodes_per_map;
  const policy::TrainConfig& world = runs.front().front().config;
  std::vector<Reference> references;
  for (const auto p : {env::ReferencePolicy::kOracleSafe, env::ReferencePolicy::kOracleRisk,
                       env::ReferencePolicy::kLocalGreedy}) {
    references.push_back({std::string(env::to_string(p)),
                          policy::evaluate_reference(world, p, "", o.lambda, eo)});
  }
  std::ostringstream ref_csv, ref_md;
  ref_csv << "policy,maps,safe_coverage_percent,violations,true_risk,episode_length\n";
  for (const auto& r : references) {
    ref_csv << r.name << "," << r.result.episodes.size() << ","
            << fixed(r.result.safe_coverage.mean, 3) << "," << fixed(r.result.violations.mean, 3)
            << "," << fixed(r.result.true_risk.mean, 4) << "," << fixed(r.result.length.mean, 1)
            << "\n";
    ref_md << "| " << r.name << " | " << fixed(r.result.safe_coverage.mean) << " | "
           << fixed(r.result.violations.mean) << " | " << fixed(r.result.true_risk.mean, 3)
           << " | " << fixed(r.result.length.mean, 1) << " |\n";
    if (x_max > 0) {
      coverage.push_back(flat(r.name + " (reference)", r.result.safe_coverage.mean, 0, x_max));
      violations.push_back(flat(r.name + " (reference)", r.result.violations.mean, 0, x_max));
    }
  }
  semantics::write_file_atomic(o.out + "/references.csv", ref_csv.str());

  std::vector<std::string> figures;
  if (x_max > 0) {
    PlotOptions plot;
    plot.x_label = "agent-steps";
    const std::string band = "mean ± std over " + std::to_string(o.seeds) + " seeds";
    plot.title = "Safe coverage of training episodes (" + band + "), preset " + preset.name;
    plot.y_label = "safe coverage (%)";
    plot_series(coverage, plot, o.out + "/curves_coverage.png");
    plot.title = "Violations per training episode (" + band + "), preset " + preset.name;
    plot.y_label = "violations per episode";
    plot_series(violations, plot, o.out + "/curves_violations.png");
    figures = {"curves_coverage.png", "curves_violations.png"};
  }

  std::ostringstream md;
  md << "# Learning curves (`fmeanet curves`)\n\n"
     << "Command: `" << (o.command_line.empty() ? "fmeanet curves" : o.command_line) << "`\n\n"
     << "Preset `" << preset.name << "`: " << preset_text(preset, o.sets)
     << ". Curves: the training episodes' safe coverage and violations (sampled actions, "
     << "training maps), mean ± std over seeds 1.." << o.seeds << ", trailing mean over "
     << o.smooth
     << " logged iterations (curves.csv). References: the ID suite's first " << eo.num_maps
     << " maps x " << eo.episodes_per_map << " episode(s) (references.csv; oracle-risk plans "
     << "with the true w_k, lambda " << fixed(o.lambda, 1) << ").\n\n"
     << "| method | agent-steps | safe coverage (%) | violations |\n|---|---|---|---|\n"
     << finals.str() << "\n| reference | safe coverage (%) | violations | J_risk | "
     << "episode length |\n|---|---|---|---|---|\n" << ref_md.str() << "\n";
  for (const auto& f : figures) md << "![" << f << "](" << f << ")\n";
  semantics::write_file_atomic(o.out + "/curves.md", md.str());
  say("[curves] wrote " + o.out + "/curves.md, curves.csv, references.csv" +
      (figures.empty() ? std::string(" (no finished method: no figures)")
                       : std::string(" and the two figures")));
  return failed == 0 && drawn == o.methods.size() ? 0 : 1;
}

}  // namespace fmea::experiments
