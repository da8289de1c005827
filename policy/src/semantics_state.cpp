#include "fmea/policy/semantics_state.hpp"

#include "fmea/policy/config.hpp"
#include "fmea/semantics/distance.hpp"
#include "fmea/solvers/online_calibrator.hpp"

#include <cassert>

namespace fmea::policy {

struct SemanticsState::Calibrator {
  explicit Calibrator(solvers::OnlineCalibrator c) : online(std::move(c)) {}
  solvers::OnlineCalibrator online;
};

SemanticsState::SemanticsState() = default;
SemanticsState::SemanticsState(SemanticsState&&) noexcept = default;
SemanticsState& SemanticsState::operator=(SemanticsState&&) noexcept = default;
SemanticsState::~SemanticsState() = default;

SemanticsState::SemanticsState(const semantics::Tables& prior, const semantics::Tables& truth,
                               const TrainConfig& config)
    : prior_(prior), current_(prior), truth_(truth), calibrate_(config.calibrate) {
  if (!calibrate_) return;
  solvers::OnlineCalibratorOptions options;
  options.buffer_capacity = static_cast<std::size_t>(config.calib_buffer);
  options.calibration.prior_strength = config.calib_prior_strength;
  if (config.lambda_kl > 0.0) options.calibration.lambda_kl = config.lambda_kl;
  options.calibration.gating.tau_conf = config.tau_conf;
  options.calibration.max_step = config.calib_max_step;
  calibrator_ = std::make_unique<Calibrator>(solvers::OnlineCalibrator(prior, options));
}

void SemanticsState::observe(std::span<const semantics::Event> events) {
  if (!calibrator_) return;
  for (const auto& e : events) calibrator_->online.add(e);
}

CalibrationStep SemanticsState::distances() const {
  CalibrationStep s;
  const auto to_prior = semantics::distance(current_, prior_);
  s.kl_to_prior = to_prior.total_kl;
  s.max_change_from_prior = to_prior.max_abs;
  s.max_error_to_truth = semantics::distance(current_, truth_).max_abs;
  s.buffered_events = calibrator_ ? static_cast<int>(calibrator_->online.size()) : 0;
  return s;
}

CalibrationStep SemanticsState::update() {
  if (!calibrator_ || calibrator_->online.size() == 0) return distances();
  calibrator_->online.update();
  current_ = calibrator_->online.tables();
  CalibrationStep s = distances();
  s.changed = true;
  return s;
}

void SemanticsState::set_current(const semantics::Tables& tables) {
  assert(tables.schema == current_.schema);
  current_ = tables;
  if (calibrator_) calibrator_->online.set_tables(tables);
}

void SemanticsState::save_buffer(const std::string& path) const {
  semantics::save_event_log(path, prior_.schema,
                            calibrator_ ? calibrator_->online.buffered_events()
                                        : std::vector<semantics::Event>{});
}

void SemanticsState::load_buffer(const std::string& jsonl, const std::string& source) {
  const auto log = semantics::parse_event_log(jsonl, prior_.schema, {}, source);
  if (!calibrator_) return;
  calibrator_->online.clear();
  calibrator_->online.add(log.events);
}

}  // namespace fmea::policy
