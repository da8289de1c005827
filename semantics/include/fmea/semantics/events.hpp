// Diagnostic event records and the JSONL event log (docs/formats.md).
//
// One JSON object per line, e.g.
//   {"episode": 3, "t": 12, "agent": 0, "cause": "slippery_terrain", "mode": "slip",
//    "effect": "delay", "confidence": 0.93}
// `cause` (an id) or `cause_belief` ({"id": p, ...}, summing to 1); `mode` / `effect` an id or null
// when not observed; `confidence` in [0, 1], default 1; `episode`, `t`, `agent` optional.
//
// The diagnostic model that produces events (shared by the grid world and `simulate-events`):
// given the true cause c, a failure mode m ~ P*(M|c) and an effect e ~ P*(E|m) are drawn; the
// diagnostic reports m with probability `mode_accuracy`, else a mode drawn uniformly over all
// modes (which may be m again); likewise e with `effect_accuracy`. The confidence q is drawn
// uniformly in [correct_confidence_low, 1] when both reports are right and uniformly in
// [0, wrong_confidence_high] when either is wrong, so gating on q removes most wrong reports.
#pragma once

#include "fmea/semantics/tables.hpp"

#include <cstdint>
#include <map>
#include <random>
#include <string>
#include <vector>

namespace fmea::semantics {

struct Event {
  int episode = -1;  // -1: absent
  int t = -1;
  int agent = -1;
  int cause = -1;       // cause index, or -1 when cause_belief is given instead
  Vector cause_belief;  // |C| entries when cause == -1, else empty
  int mode = -1;        // -1: not observed
  int effect = -1;      // -1: not observed
  double confidence = 1.0;
  // An audit's finding (a teardown, a review of the recording): the true mode and effect of this
  // failure, whatever the diagnostic reported; -1: not audited. Calibration estimates the
  // diagnostic's accuracy from the audited events (solvers/accuracy.hpp).
  int confirmed_mode = -1;
  int confirmed_effect = -1;

  bool operator==(const Event& other) const;
};

// One JSON line (no trailing newline).
std::string format_event(const Schema& schema, const Event& event);

struct EventLogOptions {
  // Skip bad lines instead of failing on the first one; the counts are reported.
  bool skip_bad = false;
  // Tolerance on |sum of cause_belief - 1|.
  double belief_tolerance = 1e-6;

  // is_valid_tolerance(belief_tolerance); parse_event_log and load_event_log throw
  // std::invalid_argument("invalid EventLogOptions: ...") otherwise, before reading a line.
  bool is_valid(std::string* error) const;
};

struct EventLog {
  std::vector<Event> events;
  std::size_t lines_read = 0;      // non-empty lines
  std::size_t bad_lines = 0;       // skipped with skip_bad
  std::map<std::string, std::size_t> bad_by_kind;  // e.g. "unknown id": 3
  std::vector<std::string> first_errors;          // up to 10 messages "file:line: problem"
};

// Parses a JSONL text; `source` names it in errors. Without skip_bad the first bad line throws
// std::runtime_error "source:LINE: problem".
EventLog parse_event_log(const std::string& text, const Schema& schema,
                         const EventLogOptions& options = {}, const std::string& source = "<string>");
EventLog load_event_log(const std::string& path, const Schema& schema,
                        const EventLogOptions& options = {});
// Writes all events as JSONL, atomically.
void save_event_log(const std::string& path, const Schema& schema,
                    const std::vector<Event>& events);

struct DiagnosticModel {
  double mode_accuracy = 0.9;
  double effect_accuracy = 0.9;
  double correct_confidence_low = 0.5;
  double wrong_confidence_high = 0.6;
  // Probability that the mode / effect is observed at all (else reported as null).
  double mode_observed = 1.0;
  double effect_observed = 1.0;
  // Fraction of failures an audit confirms (their true mode and effect written as
  // confirmed_mode / confirmed_effect), in [0, 1]. Drawn from a generator of its own, so the
  // reports are the same whatever the fraction.
  double audit_fraction = 0.0;

  bool is_valid(std::string* error) const;
};

// What really happened and what the diagnostic reported.
struct FailureSample {
  int true_mode = 0;
  int true_effect = 0;
  Event event;  // cause set; episode/t/agent left for the caller
};

// Draws one failure of cause `cause` from the true tables and its diagnostic report.
FailureSample sample_failure(const Tables& truth, int cause, const DiagnosticModel& diagnostic,
                             std::mt19937_64& rng);

// `n` events with causes drawn from `cause_weights` (uniform when empty), seeded.
std::vector<Event> simulate_events(const Tables& truth, std::size_t n, std::uint64_t seed,
                                   const DiagnosticModel& diagnostic,
                                   const Vector& cause_weights = Vector());

}  // namespace fmea::semantics
