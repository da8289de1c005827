#include "job_pool.hpp"

#include "fmea/semantics/progress.hpp"

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <iomanip>
#include <map>
#include <sstream>
#include <stdexcept>
#include <thread>

extern char** environ;

namespace fmea::experiments::internal {
namespace {

using Clock = std::chrono::steady_clock;

double since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

// The parent's environment without the named variables.
std::vector<std::string> child_environment(const std::vector<std::string>& unset) {
  std::vector<std::string> env;
  for (char** e = environ; e && *e; ++e) {
    const std::string kv = *e;
    const std::string key = kv.substr(0, kv.find('='));
    if (std::find(unset.begin(), unset.end(), key) == unset.end()) env.push_back(kv);
  }
  return env;
}

pid_t spawn(const Job& job, const std::vector<std::string>& env) {
  std::filesystem::create_directories(std::filesystem::path(job.log).parent_path());
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, job.log.c_str(),
                                   O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&actions, STDOUT_FILENO, STDERR_FILENO);
  posix_spawn_file_actions_addclose(&actions, STDIN_FILENO);
  std::vector<char*> argv, envp;
  for (const auto& a : job.argv) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  for (const auto& e : env) envp.push_back(const_cast<char*>(e.c_str()));
  envp.push_back(nullptr);
  pid_t pid = 0;
  const int rc = posix_spawn(&pid, job.argv.at(0).c_str(), &actions, nullptr, argv.data(),
                             envp.data());
  posix_spawn_file_actions_destroy(&actions);
  if (rc != 0) {
    throw std::runtime_error("cannot start job " + job.name + " (" + job.argv[0] +
                             "): " + std::strerror(rc));
  }
  return pid;
}

}  // namespace

std::vector<JobOutcome> run_jobs(const std::vector<Job>& jobs, int slots,
                                 const std::vector<std::string>& unset_env,
                                 const std::function<void(const std::string&)>& progress,
                                 double progress_every) {
  for (std::size_t i = 0; i < jobs.size(); ++i) {
    for (int d : jobs[i].deps) {
      if (d < 0 || static_cast<std::size_t>(d) >= i) {
        throw std::invalid_argument("job " + jobs[i].name + " depends on job " +
                                    std::to_string(d) + ", which does not come before it");
      }
    }
  }
  const auto env = child_environment(unset_env);
  std::vector<JobOutcome> outcome(jobs.size());
  std::map<pid_t, std::size_t> running;
  std::vector<Clock::time_point> started(jobs.size());
  const auto start = Clock::now();
  auto last_report = start;
  int finished = 0, failed = 0, skipped = 0;
  // Summed durations and counts of the succeeded jobs, per kind, for the ETA.
  std::map<std::string, std::pair<double, int>> work;
  double work_seconds = 0.0;

  auto report = [&] {
    std::ostringstream o;
    const int total = static_cast<int>(jobs.size());
    o << "[jobs] " << finished << "/" << total << " jobs done";
    if (failed) o << ", " << failed << " failed";
    if (skipped) o << ", " << skipped << " skipped";
    o << ", " << running.size() << " running";
    const int succeeded = finished - failed - skipped;
    const double elapsed = since(start);
    if (succeeded > 0) {
      const double per_minute = 60.0 * succeeded / std::max(elapsed, 1e-9);
      double left = 0.0;  // estimated seconds of work not done yet
      for (std::size_t i = 0; i < jobs.size(); ++i) {
        if (outcome[i].state != JobState::kPending && outcome[i].state != JobState::kRunning) {
          continue;
        }
        const auto w = work.find(jobs[i].kind);
        double mean = w != work.end() ? w->second.first / w->second.second
                                      : work_seconds / succeeded;
        if (outcome[i].state == JobState::kRunning) mean = std::max(0.0, mean - since(started[i]));
        left += mean;
      }
      const double eta = left / std::max(slots, 1);
      o << std::fixed << std::setprecision(1) << "; " << per_minute << " jobs/min, elapsed "
        << semantics::duration_text(elapsed) << ", ETA " << semantics::duration_text(eta);
    }
    for (const auto& [pid, i] : running) {
      o << "\n    running " << jobs[i].name << " ("
        << semantics::duration_text(since(started[i])) << ")";
    }
    progress(o.str());
    last_report = Clock::now();
  };

  std::size_t next = 0;  // jobs before `next` are all started or settled
  bool changed = false;  // a job ended since the last report
  while (finished < static_cast<int>(jobs.size())) {
    // Start ready jobs in order; settle jobs whose dependency failed.
    for (std::size_t i = next; i < jobs.size() && running.size() < static_cast<std::size_t>(slots);
         ++i) {
      if (outcome[i].state != JobState::kPending) continue;
      bool ready = true, doomed = false;
      for (int d : jobs[i].deps) {
        const auto s = outcome[static_cast<std::size_t>(d)].state;
        if (s == JobState::kFailed || s == JobState::kSkipped) doomed = true;
        if (s != JobState::kSucceeded) ready = false;
      }
      if (doomed) {
        outcome[i].state = JobState::kSkipped;
        ++finished;
        ++skipped;
        progress("[jobs] skipped " + jobs[i].name + ": a job it needs failed");
        continue;
      }
      if (!ready) continue;
      started[i] = Clock::now();
      running[spawn(jobs[i], env)] = i;
      outcome[i].state = JobState::kRunning;
    }
    while (next < jobs.size() && outcome[next].state != JobState::kPending) ++next;
    // Reported once the freed slots are refilled, so "running" counts what runs.
    if (changed) {
      report();
      changed = false;
    }

    if (running.empty()) {
      if (finished < static_cast<int>(jobs.size())) {
        throw std::logic_error("job pool: nothing runs and nothing can start");
      }
      break;
    }
    int status = 0;
    const pid_t pid = waitpid(-1, &status, WNOHANG);
    if (pid == 0) {
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
      if (since(last_report) >= progress_every) report();
      continue;
    }
    if (pid < 0) {
      if (errno == EINTR) continue;
      throw std::runtime_error(std::string("job pool: waitpid failed: ") + std::strerror(errno));
    }
    const auto it = running.find(pid);
    if (it == running.end()) continue;  // not ours
    const std::size_t i = it->second;
    running.erase(it);
    JobOutcome& o = outcome[i];
    o.seconds = since(started[i]);
    ++finished;
    if (WIFEXITED(status) && WEXITSTATUS(status) == 0) {
      o.state = JobState::kSucceeded;
      work_seconds += o.seconds;
      work[jobs[i].kind].first += o.seconds;
      ++work[jobs[i].kind].second;
      changed = true;
    } else {
      o.state = JobState::kFailed;
      o.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
      ++failed;
      progress("[jobs] FAILED " + jobs[i].name + " (exit " + std::to_string(o.exit_code) +
               " after " + semantics::duration_text(o.seconds) + "); its log: " + jobs[i].log);
      changed = true;
    }
  }
  if (changed) report();
  return outcome;
}

}  // namespace fmea::experiments::internal
