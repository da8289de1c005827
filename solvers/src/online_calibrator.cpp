#include "fmea/solvers/online_calibrator.hpp"

#include <stdexcept>

namespace fmea::solvers {
namespace {

const OnlineCalibratorOptions& validated(const OnlineCalibratorOptions& options) {
  std::string error;
  if (!options.is_valid(&error)) throw std::invalid_argument("online calibrator options: " + error);
  return options;
}

}  // namespace

CalibrationOptions default_online_calibration_options() {
  CalibrationOptions options;
  options.max_step = 0.02;
  options.coupled_solve = CoupledSolve::kEm;
  options.max_em_iterations = 1;
  return options;
}

bool OnlineCalibratorOptions::is_valid(std::string* error) const {
  if (buffer_capacity < 1) {
    if (error != nullptr) *error = "buffer_capacity = 0: expected at least 1 event";
    return false;
  }
  return calibration.is_valid(error);
}

OnlineCalibrator::OnlineCalibrator(semantics::Tables prior, OnlineCalibratorOptions options)
    : OnlineCalibrator(prior, prior, std::move(options)) {}

OnlineCalibrator::OnlineCalibrator(semantics::Tables prior, semantics::Tables current,
                                   OnlineCalibratorOptions options)
    : options_(validated(options)),
      prior_(std::move(prior)),
      current_(std::move(current)),
      calibrator_(options_.calibration),
      statistics_(prior_.schema, options_.calibration.gating),
      ring_(options_.buffer_capacity) {
  const std::string problem = prior_.check(1e-6);
  if (!problem.empty()) throw std::invalid_argument("prior: " + problem);
  set_tables(current_);
}

void OnlineCalibrator::set_tables(const semantics::Tables& tables) {
  const std::string problem = tables.check(1e-6);
  if (!problem.empty()) throw std::invalid_argument("tables: " + problem);
  if (!tables.schema.same_nodes(prior_.schema) || tables.cm_support != prior_.cm_support || tables.me_support != prior_.me_support) {
    throw std::invalid_argument("tables: other nodes or links than the prior");
  }
  current_ = tables;
}

void OnlineCalibrator::set_reference(const semantics::Tables& reference) {
  const std::string problem = reference.check(1e-6);
  if (!problem.empty()) throw std::invalid_argument("reference: " + problem);
  if (!reference.schema.same_nodes(prior_.schema)) {
    throw std::invalid_argument("reference: other nodes than the prior");
  }
  reference_ = reference;
}

void OnlineCalibrator::add(const semantics::Event& event) {
  statistics_.add(event);  // checks the event first: nothing changes if it is rejected
  if (size_ == ring_.size()) {
    statistics_.remove(ring_[head_]);
  } else {
    ++size_;
  }
  ring_[head_] = event;
  head_ = (head_ + 1) % ring_.size();
  ++total_added_;
}

void OnlineCalibrator::add(const std::vector<semantics::Event>& events) {
  for (const auto& e : events) statistics_.check(e);  // all or nothing
  for (const auto& e : events) add(e);
}

CalibrationReport OnlineCalibrator::update() {
  CalibrationReport report = calibrator_.calibrate(prior_, current_, statistics_,
                                                   reference_ ? &*reference_ : nullptr);
  current_ = report.tables;
  return report;
}

std::vector<semantics::Event> OnlineCalibrator::buffered_events() const {
  std::vector<semantics::Event> events;
  events.reserve(size_);
  const std::size_t oldest = size_ == ring_.size() ? head_ : 0;
  for (std::size_t i = 0; i < size_; ++i) events.push_back(ring_[(oldest + i) % ring_.size()]);
  return events;
}

void OnlineCalibrator::clear() {
  statistics_.clear();
  size_ = 0;
  head_ = 0;
}

}  // namespace fmea::solvers
