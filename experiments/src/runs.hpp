// Training runs on disk, shared by `fmeanet reproduce` and `fmeanet curves`: whether a planned
// run is missing, partial or done (and that the folder holds this run, not another), and the
// command line that trains or resumes it.
#pragma once

#include "fmea/experiments/reproduce.hpp"

#include "job_pool.hpp"

#include <nlohmann/json.hpp>

#include <functional>
#include <string>
#include <vector>

namespace fmea::experiments::internal {

// Throws std::runtime_error naming the file when it cannot be read or is not JSON.
nlohmann::json read_json(const std::string& path);

enum class RunStatus { kMissing, kPartial, kDone };

// Throws std::runtime_error naming the file and field when the folder holds another run.
RunStatus run_status(const TrainJob& job);
// The agent-steps the run's checkpoint holds (0 when it has none): what a resume starts from.
std::int64_t trained_agent_steps(const TrainJob& job);

// `fmeanet-learn train` for a missing run (writes nothing: the caller writes DIR/request.json
// first, see write_request), `train --resume` for a partial one.
std::vector<std::string> train_argv(const std::string& exe, const TrainJob& job,
                                    RunStatus status, int threads);

// Creates the run's folder and writes DIR/request.json, the config train_argv starts it from.
void write_request(const TrainJob& job);

// The job that trains (or resumes) `run`, named "train <its folder relative to out>". For a
// missing or partial run it first writes DIR/request.json (write_request) unless `dry_run`.
Job train_job(const std::string& exe, const std::string& out, const TrainJob& run,
              RunStatus status, int threads, bool dry_run);

// The progress lines of a reproduction or of curves: each goes to stderr and is appended to the
// log file (created; an empty path: stderr only). A failure to append is said once on stderr, naming the file and the
// reason, and does not stop the jobs (which run with their own logs).
std::function<void(const std::string&)> progress_log(const std::string& path);

// --dry-run: says each job's command line.
void list_jobs(const std::vector<Job>& jobs, const std::function<void(const std::string&)>& say);

// LibTorch threads per job: `threads` when set, else the cores shared by `jobs` (at least 1).
int threads_per_job(int threads, int jobs);

// Environment variables the children of a reproduction must not inherit: they are
// single-process runs and must not join this process's rendezvous.
const std::vector<std::string>& child_unset_env();

}  // namespace fmea::experiments::internal
