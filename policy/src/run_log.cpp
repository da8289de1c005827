// The run's folder (trainer.hpp): its claim by train() (the lock, config.json), the
// IterationLog's CSV and JSONL rows, their trimming on resume, and the progress line.
#include "fmea/policy/trainer.hpp"

#include "run_folder.hpp"

#include "fmea/semantics/folder_lock.hpp"
#include "fmea/semantics/json_io.hpp"
#include "fmea/semantics/progress.hpp"
#include "fmea/semantics/strict_json.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <exception>
#include <filesystem>
#include <iomanip>
#include <optional>
#include <sstream>
#include <stdexcept>

namespace fmea::policy {
namespace {

// The iteration of a complete log row, or nullopt for a row cut short (a run killed while
// writing it) or otherwise unreadable.
std::optional<long long> row_iteration(const std::string& line) {
  if (line.front() == '{') {
    const auto j = nlohmann::json::parse(line, nullptr, /*allow_exceptions=*/false);
    if (!j.is_object() || !j.contains("iteration") || !j["iteration"].is_number()) {
      return std::nullopt;
    }
    return static_cast<long long>(j["iteration"].get<double>());
  }
  if (std::count(line.begin(), line.end(), ',') + 1 !=
      static_cast<std::ptrdiff_t>(iteration_log_columns().size())) {
    return std::nullopt;
  }
  long long iteration = 0;
  const auto [end, ec] = std::from_chars(line.data(), line.data() + line.size(), iteration);
  if (ec != std::errc() || *end != ',') return std::nullopt;
  return iteration;
}

}  // namespace

const std::vector<std::string>& iteration_log_columns() {
  static const std::vector<std::string> columns = {
      "iteration", "global_step", "agent_steps", "charts/episodes", "charts/episodic_return",
      "charts/safe_coverage", "charts/violations", "charts/true_risk", "charts/module_risk",
      "charts/episode_cost", "losses/policy_loss", "losses/value_loss", "losses/entropy",
      "losses/cause", "charts/cause_accuracy", "losses/approx_kl", "losses/clipfrac",
      "losses/explained_variance", "losses/cost_value",
      "charts/lagrange_multiplier", "losses/trust_region_accepted", "charts/episode_length",
      "calibration/kl_to_prior", "calibration/max_change",
      "calibration/truth_max_error", "calibration/events", "time/env", "time/inference",
      "time/update", "time/calibration", "time/comm", "charts/SPS"};
  return columns;
}

std::vector<double> iteration_log_values(const IterationLog& l) {
  return {static_cast<double>(l.iteration), static_cast<double>(l.env_steps),
          static_cast<double>(l.agent_steps), static_cast<double>(l.episodes), l.episodic_return,
          l.safe_coverage, l.violations, l.true_risk, l.module_risk, l.episode_cost,
          l.policy_loss, l.value_loss, l.entropy, l.cause_loss, l.cause_accuracy, l.approx_kl,
          l.clip_fraction, l.explained_variance, l.cost_value_loss, l.lagrange_multiplier,
          l.trust_region_accepted,
          l.episode_length, l.calibration_kl,
          l.calibration_max_change, l.calibration_truth_max_error,
          static_cast<double>(l.calibration_events), l.time_env, l.time_inference, l.time_update,
          l.time_calibration, l.time_comm, l.agent_steps_per_second};
}

void Trainer::write_log(const IterationLog& log) const {
  namespace fs = std::filesystem;
  fs::create_directories(config_.out);
  const std::string csv = config_.out + "/train.csv";
  const bool fresh = !fs::exists(csv) || fs::file_size(csv) == 0;
  const auto& cols = iteration_log_columns();
  const auto vals = iteration_log_values(log);
  std::ostringstream out;
  if (fresh) {
    for (std::size_t i = 0; i < cols.size(); ++i) out << (i ? "," : "") << cols[i];
    out << "\n";
  }
  out << std::setprecision(8);
  for (std::size_t i = 0; i < vals.size(); ++i) out << (i ? "," : "") << vals[i];
  out << "\n";
  semantics::append_to_file(csv, out.str());
  nlohmann::json j = nlohmann::json::object();
  for (std::size_t i = 0; i < cols.size(); ++i) j[cols[i]] = vals[i];
  j["method"] = config_.method;
  semantics::append_to_file(config_.out + "/train.jsonl", j.dump() + "\n");
}

namespace internal {

std::string lock_holder(const TrainConfig& config) {
  return "training run (" + config.method + ", seed " + std::to_string(config.seed) + ")";
}

void throw_on_every_rank(Communicator& comm, std::exception_ptr failure, const std::string& what) {
  if (comm.size() > 1) {
    std::string message;
    if (failure) {
      try {
        std::rethrow_exception(failure);
      } catch (const std::exception& e) {
        message = e.what();
      }
    }
    const std::string lead = comm.allgather(message).front();
    if (!lead.empty() && !failure) {
      throw std::runtime_error("rank 0 could not " + what + ": " + lead);
    }
  }
  if (failure) std::rethrow_exception(failure);
}

}  // namespace internal

void Trainer::claim_out_folder() {
  if (out_claimed_) return;
  std::exception_ptr failure;
  if (comm_->rank() == 0) {
    try {
      // Trainer::resume for training took the lock already, before it read the checkpoint.
      if (!out_lock_) {
        out_lock_ = std::make_unique<semantics::FolderLock>(config_.out,
                                                            internal::lock_holder(config_));
      }
      semantics::write_file_atomic(config_.out + "/config.json",
                                   config_to_json(config_).dump(2) + "\n");
      // Logs hold this run's rows only: a fresh run in a used folder (one killed before its
      // first checkpoint, say) starts them afresh, a resumed one keeps the rows up to its
      // checkpoint.
      trim_logs();
    } catch (const std::exception&) {
      out_lock_.reset();
      failure = std::current_exception();
    }
  }
  internal::throw_on_every_rank(*comm_, failure, "take the output folder " + config_.out);
  out_claimed_ = true;
}

void Trainer::trim_logs() const {
  // Rows logged after the checkpoint was written would otherwise appear twice after a resume.
  namespace fs = std::filesystem;
  for (const char* name : {"train.csv", "train.jsonl"}) {
    const std::string path = config_.out + "/" + name;
    if (!fs::exists(path)) continue;
    // A FIFO or a device here would block the read below, and the appends of write_log.
    semantics::require_regular_file(path);
    const std::string text = semantics::read_file(path);
    std::string kept;
    bool header = std::string(name) == "train.csv";
    // Only whole lines: a run killed mid-row leaves a last line without its newline.
    for (std::size_t at = 0, nl; (nl = text.find('\n', at)) != std::string::npos; at = nl + 1) {
      const std::string line = text.substr(at, nl - at);
      if (line.empty()) continue;
      if (header) {
        header = false;
        kept += line + "\n";
        continue;
      }
      const auto iteration = row_iteration(line);
      if (iteration && *iteration <= iteration_) kept += line + "\n";
    }
    semantics::write_file_atomic(path, kept);
  }
}

std::string Trainer::progress_line(const IterationLog& last, double rate) const {
  // Past the total (the last iteration overshoots it): nothing left.
  const double left = std::max<double>(0.0, config_.total_agent_steps - agent_steps_);
  const double eta = rate > 0 ? left / rate : -1;
  std::ostringstream line;
  line << "[" << config_.method << "] iter " << iteration_ << " | " << agent_steps_ << "/"
       << config_.total_agent_steps << " agent-steps (" << std::fixed << std::setprecision(1)
       << 100.0 * agent_steps_ / config_.total_agent_steps << "%) | " << std::setprecision(0)
       << rate << " steps/s | ETA " << semantics::duration_text(eta);
  if (last.episodes > 0) {
    // Coverage in percent, as eval, reproduce and the tables give it.
    line << " | " << last.episodes << " episodes: safe coverage " << std::setprecision(1)
         << 100.0 * last.safe_coverage << "%, violations " << last.violations
         << ", true risk " << std::setprecision(2) << last.true_risk;
  } else {
    line << " | no episode ended";
  }
  if (semantics_.calibrating()) {
    line << " | calib KL " << std::setprecision(3) << last.calibration_kl
         << ", max error to truth " << last.calibration_truth_max_error;
  }
  line << "\n";
  return line.str();
}

}  // namespace fmea::policy
