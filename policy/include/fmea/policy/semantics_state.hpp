// SemanticsState: the FMEA tables a method conditions on, and for fmea-net their online
// calibration from the diagnostic events of the world (fmea::solvers' online calibrator).
//
// `prior` is what the method was given (the expert's tables), `current` what the FMEA layer uses
// now; without calibration they stay equal. `truth` is kept only to log how far the current
// tables are from the world's real semantics; it never feeds the calibration.
#pragma once

#include "fmea/semantics/events.hpp"
#include "fmea/semantics/tables.hpp"

#include <memory>
#include <span>
#include <string>

namespace fmea::policy {

struct TrainConfig;

struct CalibrationStep {
  bool changed = false;
  double kl_to_prior = 0.0;
  double max_change_from_prior = 0.0;
  double max_error_to_truth = 0.0;
  int buffered_events = 0;
};

class SemanticsState {
 public:
  SemanticsState();
  SemanticsState(const semantics::Tables& prior, const semantics::Tables& truth,
                 const TrainConfig& config);
  SemanticsState(SemanticsState&&) noexcept;
  SemanticsState& operator=(SemanticsState&&) noexcept;
  ~SemanticsState();

  // Adds events to the calibration buffer (ignored when calibration is off).
  void observe(std::span<const semantics::Event> events);
  // One bounded calibration step (a no-op returning the distances when calibration is off).
  CalibrationStep update();

  bool calibrating() const { return calibrate_; }
  const semantics::Tables& prior() const { return prior_; }
  const semantics::Tables& current() const { return current_; }
  const semantics::Tables& truth() const { return truth_; }
  // Replaces the current tables (checkpoint restore); same schema and shapes asserted.
  void set_current(const semantics::Tables& tables);
  CalibrationStep distances() const;
  // The calibration buffer as a JSONL event log (checkpoints); empty when not calibrating.
  // load_buffer takes the log's text (read and verified with the rest of a checkpoint); `source`
  // names it in errors.
  void save_buffer(const std::string& path) const;
  void load_buffer(const std::string& jsonl, const std::string& source);

 private:
  struct Calibrator;
  semantics::Tables prior_, current_, truth_;
  bool calibrate_ = false;
  std::unique_ptr<Calibrator> calibrator_;
};

}  // namespace fmea::policy
