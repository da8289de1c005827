#include "runs.hpp"

#include "fmea/semantics/json_io.hpp"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <stdexcept>
#include <thread>

namespace fmea::experiments::internal {
namespace {

namespace fs = std::filesystem;

// Fields that may differ between a run on disk and the plan without making it another run.
bool ignored_field(const std::string& key) {
  return key == "out" || key == "threads" || key == "log_every" || key == "checkpoint_every";
}

// The first field where the run on disk differs from the plan's, "" when none does. A field
// missing on disk (a run trained before the field existed) had its default value.
std::string config_difference(const nlohmann::json& disk, const nlohmann::json& plan) {
  const nlohmann::json defaults = policy::config_to_json(policy::TrainConfig());
  for (auto it = plan.begin(); it != plan.end(); ++it) {
    if (ignored_field(it.key())) continue;
    if (!disk.contains(it.key())) {
      if (defaults.contains(it.key()) && defaults[it.key()] == it.value()) continue;
      return it.key() + " (missing on disk, " + it.value().dump() + " planned)";
    }
    if (disk[it.key()] != it.value()) {
      return it.key() + ": " + disk[it.key()].dump() + " on disk, " + it.value().dump() +
             " planned";
    }
  }
  return "";
}

}  // namespace

nlohmann::json read_json(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot read " + path);
  try {
    return nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& e) {
    throw std::runtime_error(path + ": not valid JSON (" + e.what() + ")");
  }
}

RunStatus run_status(const TrainJob& job) {
  const std::string state = job.dir + "/checkpoint/state.json";
  if (!fs::exists(state)) return RunStatus::kMissing;
  const auto disk = read_json(job.dir + "/checkpoint/config.json");
  const std::string diff = config_difference(disk, policy::config_to_json(job.config));
  if (!diff.empty()) {
    throw std::runtime_error(job.dir + " holds a run trained with other settings (" + diff +
                             "); use another --out or remove that folder");
  }
  return trained_agent_steps(job) >= job.config.total_agent_steps ? RunStatus::kDone
                                                                  : RunStatus::kPartial;
}

std::int64_t trained_agent_steps(const TrainJob& job) {
  const std::string state = job.dir + "/checkpoint/state.json";
  if (!fs::exists(state)) return 0;
  return read_json(state).at("agent_steps").get<std::int64_t>();
}

std::vector<std::string> train_argv(const std::string& exe, const TrainJob& job,
                                    RunStatus status, int threads) {
  if (status == RunStatus::kPartial) {
    return {exe, "train", "--resume", job.dir + "/checkpoint"};
  }
  return {exe, "train", "--config", job.dir + "/request.json", "--out", job.dir,
          "--set", "threads=" + std::to_string(threads)};
}

void write_request(const TrainJob& job) {
  fs::create_directories(job.dir);
  semantics::write_file_atomic(job.dir + "/request.json",
                               policy::config_to_json(job.config).dump(2) + "\n");
}

int threads_per_job(int threads, int jobs) {
  const int cores = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  return threads > 0 ? threads : std::max(1, cores / std::max(1, jobs));
}

const std::vector<std::string>& child_unset_env() {
  static const std::vector<std::string> names = {"RANK", "WORLD_SIZE", "LOCAL_RANK",
                                                 "MASTER_ADDR", "MASTER_PORT"};
  return names;
}

Job train_job(const std::string& exe, const std::string& out, const TrainJob& run,
              RunStatus status, int threads, bool dry_run) {
  if (!dry_run) write_request(run);
  return {"train " + run.dir.substr(out.size() + 1), train_argv(exe, run, status, threads),
          run.dir + "/train.log", {}, "train"};
}

std::function<void(const std::string&)> progress_log(const std::string& path) {
  auto warned = std::make_shared<bool>(false);
  return [path, warned](const std::string& line) {
    std::cerr << line << "\n" << std::flush;
    if (path.empty()) return;  // stderr only (a dry run)
    try {
      semantics::append_to_file(path, line + "\n");
    } catch (const std::runtime_error& e) {
      // Not fatal: the jobs are running and their own logs are written; say it once.
      if (!*warned) std::cerr << "warning: " << e.what() << " (progress on stderr only)\n";
      *warned = true;
    }
  };
}

void list_jobs(const std::vector<Job>& jobs, const std::function<void(const std::string&)>& say) {
  for (const auto& j : jobs) {
    std::string cmd;
    for (const auto& a : j.argv) cmd += (cmd.empty() ? "" : " ") + a;
    say("  " + cmd);
  }
}

}  // namespace fmea::experiments::internal
