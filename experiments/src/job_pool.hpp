// A small pool of child processes for independent jobs with dependencies (`--jobs N`).
// Each job is a command line whose standard output and error go to its log file. A job whose
// dependency failed is skipped, not run. Progress (done / running / failed, rate, ETA) goes to
// `progress` every `progress_every` seconds and whenever a job ends.
#pragma once

#include <functional>
#include <ostream>
#include <string>
#include <vector>

namespace fmea::experiments::internal {

struct Job {
  std::string name;               // shown in progress and errors
  std::vector<std::string> argv;  // argv[0] is the program's path
  std::string log;                // stdout and stderr of the job
  std::vector<int> deps;          // indices of jobs that must succeed first
  std::string kind;               // jobs of one kind take similar times (for the ETA)
};

enum class JobState { kPending, kRunning, kSucceeded, kFailed, kSkipped };

struct JobOutcome {
  JobState state = JobState::kPending;
  int exit_code = 0;   // of a failed job (128 + signal when killed)
  double seconds = 0.0;
};

// Runs every job, at most `slots` at once, in index order among the ready ones. Variables named
// in `unset_env` are removed from the children's environment. Returns one outcome per job.
std::vector<JobOutcome> run_jobs(const std::vector<Job>& jobs, int slots,
                                 const std::vector<std::string>& unset_env,
                                 const std::function<void(const std::string&)>& progress,
                                 double progress_every = 30.0);

}  // namespace fmea::experiments::internal
