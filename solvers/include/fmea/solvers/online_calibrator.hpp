// OnlineCalibrator: calibration inside a training loop (section III-A: "a calibration buffer with
// both normal and failure-associated events, clip updates ..., semantic updates small and
// frequent"). One per learner:
//
//   OnlineCalibrator calibrator(prior);                 // anchored at the prior, buffer 50,000
//   for (each training iteration) {
//     calibrator.add(new_events);                       // e.g. 256 events from the rollouts
//     CalibrationReport r = calibrator.update();        // one bounded update, warm-started
//     fmea_layer.set_tables(calibrator.tables());
//   }
//
// The replay buffer is a ring of the most recent `buffer_capacity` events, kept as aggregated
// statistics (EventStatistics) that are updated as events enter and leave, so an update costs the
// same whatever the buffer size when causes are known. Each update minimizes the objective of
// calibration_options.hpp over the buffer, anchored at the prior, starting from the current
// tables, and moves each row toward that optimum by at most calibration.max_step: repeated
// updates on a fixed buffer reach the offline optimum. Not thread-safe.
#pragma once

#include "fmea/semantics/events.hpp"
#include "fmea/semantics/tables.hpp"
#include "fmea/solvers/calibration_options.hpp"
#include "fmea/solvers/calibrator.hpp"
#include "fmea/solvers/event_statistics.hpp"

#include <cstddef>
#include <optional>
#include <string>
#include <vector>

namespace fmea::solvers {

// The defaults of the online calibrator: CalibrationOptions with max_step = 0.02, and coupled
// rows (cause beliefs, effects without modes, mode noise) solved by one EM iteration per update,
// which costs one pass over the buffer's distinct belief patterns instead of a joint solve. The
// EM iterations of successive updates add up: on a fixed buffer the tables reach the same
// optimum, and report.converged turns true once they are there.
CalibrationOptions default_online_calibration_options();

struct OnlineCalibratorOptions {
  CalibrationOptions calibration = default_online_calibration_options();
  // Events kept in the replay buffer (the paper's 50,000); >= 1.
  std::size_t buffer_capacity = 50000;

  // False, with what is wrong in *error.
  bool is_valid(std::string* error) const;
};

class OnlineCalibrator {
 public:
  // Anchored at `prior`, starting from it. Throws std::invalid_argument for invalid options or
  // tables.
  explicit OnlineCalibrator(semantics::Tables prior, OnlineCalibratorOptions options = {});
  // Anchored at `prior`, starting from `current` (e.g. restored from a checkpoint); same schema
  // and support.
  OnlineCalibrator(semantics::Tables prior, semantics::Tables current,
                   OnlineCalibratorOptions options);

  // Appends events to the buffer, evicting the oldest beyond capacity. Events are checked against
  // the schema first (std::invalid_argument naming the field; then none is added); below-gate
  // events take a slot too.
  void add(const semantics::Event& event);
  void add(const std::vector<semantics::Event>& events);

  // One bounded update from the current tables on the buffer; the new tables are in the report
  // and in tables(). On a numerical failure (report.converged false) the tables still move only
  // toward the best point found, within max_step.
  CalibrationReport update();

  const semantics::Tables& tables() const { return current_; }
  const semantics::Tables& prior() const { return prior_; }
  // Replace the current tables (same schema and support) without touching the buffer.
  void set_tables(const semantics::Tables& tables);
  // Tables to compare against in every report (e.g. the simulator's truth); optional.
  void set_reference(const semantics::Tables& reference);

  std::size_t size() const { return size_; }
  // The buffered events, oldest first (for checkpoints: adding them to a fresh calibrator with
  // the same options rebuilds the same statistics).
  std::vector<semantics::Event> buffered_events() const;
  std::size_t capacity() const { return ring_.size(); }
  std::size_t total_added() const { return total_added_; }
  const EventStatistics& statistics() const { return statistics_; }
  const OnlineCalibratorOptions& options() const { return options_; }
  // Empties the buffer; the tables stay.
  void clear();

 private:
  OnlineCalibratorOptions options_;
  semantics::Tables prior_;
  semantics::Tables current_;
  std::optional<semantics::Tables> reference_;
  Calibrator calibrator_;
  EventStatistics statistics_;
  std::vector<semantics::Event> ring_;
  std::size_t head_ = 0;  // next slot to write
  std::size_t size_ = 0;
  std::size_t total_added_ = 0;
};

}  // namespace fmea::solvers
