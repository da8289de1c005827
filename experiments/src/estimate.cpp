#include "estimate.hpp"

#include "fmea/policy/evaluate.hpp"
#include "fmea/policy/trainer.hpp"
#include "fmea/semantics/progress.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <limits>
#include <memory>
#include <sstream>
#include <thread>

namespace fmea::experiments::internal {

namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

std::string thousands(double value) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.0f", value);
  std::string digits = buf, out;
  for (std::size_t i = 0; i < digits.size(); ++i) {
    if (i > 0 && (digits.size() - i) % 3 == 0 && digits[i - 1] != '-') out += ',';
    out += digits[i];
  }
  return out;
}

// duration_text, with tenths below 10 s (a job's start-up, an evaluation).
std::string duration(double seconds) {
  if (seconds >= 10.0) return semantics::duration_text(seconds);
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f s", seconds);
  return buf;
}

}  // namespace

std::string speed_key(const policy::TrainConfig& config) {
  nlohmann::json j = policy::config_to_json(config);
  for (const char* field : {"seed", "out", "prior_graph", "world_graph", "total_agent_steps",
                            "threads", "checkpoint_every"}) {
    j.erase(field);
  }
  return j.dump();
}

std::map<std::string, ProbeRate> probe_rates(
    const std::map<std::string, policy::TrainConfig>& runs,
    const std::map<std::string, policy::EvalOptions>& evals, int threads, int copies,
    int iterations, const std::function<void(const std::string&)>& say) {
  std::map<std::string, ProbeRate> rates;
  for (const auto& [key, run] : runs) {
    policy::TrainConfig c = run;
    c.threads = threads;
    c.out.clear();
    const std::int64_t per_iteration =
        static_cast<std::int64_t>(c.num_envs) * c.rollout_steps * c.num_agents;
    c.total_agent_steps = per_iteration * std::max(2, iterations);
    // `copies` trainers at once, in threads, as the pool runs that many jobs at once: on a
    // machine of few cores they share the cores' caches and memory bandwidth, and each one's
    // speed is what a job will see.
    std::vector<std::unique_ptr<policy::Trainer>> trainers;
    for (int k = 0; k < std::max(1, copies); ++k) {
      trainers.push_back(std::make_unique<policy::Trainer>(c));
      trainers.back()->iterate();  // warm-up: first allocations, thread pools
    }
    const int timed = std::max(2, iterations) - 1;
    const auto start = Clock::now();
    {
      std::vector<std::thread> threads_running;
      for (auto& trainer : trainers) {
        threads_running.emplace_back([&trainer, timed] {
          for (int i = 0; i < timed; ++i) trainer->iterate();
        });
      }
      for (auto& t : threads_running) t.join();
    }
    ProbeRate rate;
    rate.agent_steps_per_second =
        static_cast<double>(per_iteration) * timed / seconds_since(start);
    policy::Trainer& trainer = *trainers.front();
    std::ostringstream line;
    line << "[estimate] probe " << c.method << " " << c.width << "x" << c.height << " N="
         << c.num_agents << ": " << thousands(rate.agent_steps_per_second)
         << " agent-steps/s per run with " << trainers.size() << " at once";
    if (auto it = evals.find(key); it != evals.end()) {
      policy::EvalOptions o = it->second;
      o.deployment_rounds = 1;
      o.progress = nullptr;
      const auto eval_start = Clock::now();
      policy::evaluate(trainer.network(), trainer.config(), trainer.semantics().current(), o);
      rate.seconds_per_episode_round =
          seconds_since(eval_start) / (static_cast<double>(o.num_maps) * o.episodes_per_map);
      line << "; evaluation " << std::fixed;
      line.precision(2);
      line << rate.seconds_per_episode_round << " s per episode (" << o.suite << ", "
           << o.num_maps * o.episodes_per_map << " episodes at once)";
    }
    say(line.str());
    rates[key] = rate;
  }
  return rates;
}

double schedule_seconds(const std::vector<Job>& jobs, const std::vector<double>& seconds,
                        int slots) {
  // The pool's rule (job_pool.cpp): whenever a slot is free, start the first pending job whose
  // deps have all finished; otherwise wait for the next running job to finish.
  constexpr double kNotYet = std::numeric_limits<double>::infinity();
  std::vector<double> finish(jobs.size(), kNotYet);
  std::vector<bool> started(jobs.size(), false);
  std::vector<double> running;  // finish times
  double now = 0.0, wall = 0.0;
  std::size_t left = jobs.size();
  while (left > 0) {
    bool launched = false;
    if (static_cast<int>(running.size()) < std::max(1, slots)) {
      for (std::size_t i = 0; i < jobs.size(); ++i) {
        if (started[i]) continue;
        bool ready = true;
        for (int d : jobs[i].deps) ready = ready && finish[static_cast<std::size_t>(d)] <= now;
        if (!ready) continue;
        started[i] = true;
        finish[i] = now + seconds[i];
        running.push_back(finish[i]);
        wall = std::max(wall, finish[i]);
        --left;
        launched = true;
        break;
      }
    }
    if (launched) continue;
    if (running.empty()) break;  // a dependency cycle or a missing dep: nothing can start
    const auto first = std::min_element(running.begin(), running.end());
    now = *first;
    running.erase(first);
  }
  return wall;
}

// The wall time of starting fmeanet-learn (loading LibTorch) and exiting: `--help`, run as
// the pool runs jobs; 0 when it cannot be run.
double startup_seconds(const std::string& learn_exe) {
  if (learn_exe.empty()) return 0.0;
  const auto start = Clock::now();
  const auto outcome =
      run_jobs({{"start-up probe", {learn_exe, "--help"}, "/dev/null", {}, "probe"}}, 1, {},
               [](const std::string&) {}, 1e9);
  return outcome.at(0).state == JobState::kSucceeded ? seconds_since(start) : 0.0;
}

std::string estimate_dry_run(const std::vector<Job>& jobs, const std::vector<JobCost>& costs,
                             const std::map<std::string, policy::TrainConfig>& runs,
                             const std::map<std::string, policy::EvalOptions>& evals, int slots,
                             int threads, const std::string& learn_exe,
                             const std::function<void(const std::string&)>& say) {
  if (jobs.empty()) return "estimated wall time 0 s: nothing to run";
  const auto start = Clock::now();
  const double startup = startup_seconds(learn_exe);
  int trains_planned = 0;
  for (const JobCost& cost : costs) trains_planned += cost.train_agent_steps > 0.0;
  const int copies = std::max(1, std::min(slots, trains_planned));
  const auto rates = probe_rates(runs, evals, threads, copies, 3, say);
  std::vector<double> seconds(jobs.size(), 0.0);
  double train_steps = 0.0, train_seconds = 0.0, eval_seconds = 0.0;
  int trains = 0, evaluations = 0, unprobed = 0;
  for (std::size_t i = 0; i < jobs.size(); ++i) {
    const JobCost& cost = costs[i];
    const auto rate = rates.find(cost.key);
    if (cost.train_agent_steps > 0.0) {
      ++trains;
      train_steps += cost.train_agent_steps;
      seconds[i] = startup + (rate == rates.end() ? 0.0
                                                  : cost.train_agent_steps /
                                                        rate->second.agent_steps_per_second);
      train_seconds += seconds[i] - startup;
    } else {
      ++evaluations;
      seconds[i] = startup;
      if (rate == rates.end() || rate->second.seconds_per_episode_round <= 0.0) {
        ++unprobed;
      } else {
        seconds[i] += cost.eval_episode_rounds * rate->second.seconds_per_episode_round;
      }
      eval_seconds += seconds[i];
    }
  }
  const double wall = schedule_seconds(jobs, seconds, slots);
  std::ostringstream o;
  o << "estimated wall time " << semantics::duration_text(wall) << " (" << trains
    << " training run(s), " << thousands(train_steps) << " agent-steps";
  if (train_seconds > 0.0) {
    o << " at " << thousands(train_steps / train_seconds) << " agent-steps/s on average";
  }
  o << "; " << evaluations << " evaluation(s)";
  if (evaluations > 0) {
    o << ", " << duration(eval_seconds / std::max(1, evaluations - unprobed)) << " each";
  }
  o << "; " << slots << " at once, " << threads << " LibTorch thread(s) each), from a probe of "
    << duration(seconds_since(start))
    << " on this machine as it is now (every job's process start-up, "
    << duration(startup)
    << ", included; another load on the cores makes every job slower; checkpoint writes are "
       "left out";
  if (unprobed > 0) o << "; " << unprobed << " evaluation(s) of unprobed kinds counted as 0";
  o << ")";
  return o.str();
}

}  // namespace fmea::experiments::internal
