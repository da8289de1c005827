// The wall time a reproduction or a set of curves will take, estimated before it runs
// (`--dry-run`) from a short probe measured on this machine: a few training iterations of each
// kind of run and one round of an evaluation, in this process, with the LibTorch threads each
// job will get. Shared by `fmeanet reproduce` and `fmeanet curves`.
#pragma once

#include "fmea/experiments/reproduce.hpp"

#include "job_pool.hpp"

#include <functional>
#include <map>
#include <string>
#include <vector>

namespace fmea::experiments::internal {

// What a job costs: the agent-steps a training job still has to run (of a run whose speed key
// is `key`), or the evaluation episodes x rounds an evaluation job plays.
struct JobCost {
  std::string key;                 // speed_key of the run trained or evaluated
  double train_agent_steps = 0.0;  // a training job
  double eval_episode_rounds = 0.0;  // an evaluation job: maps x episodes per map x rounds
};

// The settings of a run that its speed depends on (its config without seed, priors, output
// folder, total and threads): runs with one key train at one speed.
std::string speed_key(const policy::TrainConfig& config);

struct ProbeRate {
  double agent_steps_per_second = 0.0;     // training, iterations after the first
  double seconds_per_episode_round = 0.0;  // evaluation (0: not probed)
};

// Probes each kind of run once: `runs` maps a speed key to one config of that kind, `evals` to
// the options of one of its evaluations (may be missing). Each probe trains `copies` runs of
// the kind at once in threads (as the pool runs that many jobs at once, sharing the cores) for
// `iterations` iterations (the first not timed: warm-up), and plays one round of the evaluation,
// in this process, writing nothing; `say` gets one line per probe.
std::map<std::string, ProbeRate> probe_rates(
    const std::map<std::string, policy::TrainConfig>& runs,
    const std::map<std::string, policy::EvalOptions>& evals, int threads, int copies,
    int iterations, const std::function<void(const std::string&)>& say);

// The wall time of the jobs, each taking seconds[i], run by the job pool's rule: whenever one
// of `slots` is free, the first job (by index) whose deps have all finished starts.
double schedule_seconds(const std::vector<Job>& jobs, const std::vector<double>& seconds,
                        int slots);

// The estimate in words, one line: "estimated wall time 1 h 12 min (4 training runs, 2.4M
// agent-steps at 7,012 agent-steps/s; 8 evaluations, 3 s each; 2 at once), from a probe of
// 14 s", with what it leaves out. Every job also pays the start-up of `learn_exe` (measured by
// running it with --help; 0 when empty).
std::string estimate_dry_run(const std::vector<Job>& jobs, const std::vector<JobCost>& costs,
                             const std::map<std::string, policy::TrainConfig>& runs,
                             const std::map<std::string, policy::EvalOptions>& evals, int slots,
                             int threads, const std::string& learn_exe,
                             const std::function<void(const std::string&)>& say);

}  // namespace fmea::experiments::internal
