// EventStatistics: what the calibration objective needs to know about a set of events.
//
// With a known (one-hot) cause the objective depends on the events only through the number of
// each pattern (cause, reported mode or none, reported effect or none), so such events are summed
// into a |C| x (|M|+1) x (|E|+1) tensor: a log of any length costs the solver the same. An event
// with a cause belief (not one-hot) couples the rows of w_cm and cannot be summed that way; it is
// kept as a BeliefPattern, and only events with exactly the same belief, mode and effect share
// one. A belief with a single entry equal to 1 counts as a known cause.
//
// Gating happens here: events with confidence < gating.tau_conf are counted, not used. add() and
// remove() are exact inverses (the online calibrator's replay buffer evicts with remove()). The
// audits of the used events are counted too (audits()).
#pragma once

#include "fmea/semantics/events.hpp"
#include "fmea/semantics/tables.hpp"
#include "fmea/solvers/calibration_options.hpp"

#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>

namespace fmea::solvers {

struct BeliefPattern {
  std::vector<std::pair<int, double>> belief;  // (cause, p) for every p > 0, by cause
  int mode = -1;             // reported mode, -1: none
  int effect = -1;           // reported effect, -1: none
  double weight = 0.0;       // total weight of its events
  std::uint32_t events = 0;  // number of its events
};

class EventStatistics {
 public:
  EventStatistics() = default;
  EventStatistics(int num_causes, int num_modes, int num_effects, EventGating gating = {});
  explicit EventStatistics(const semantics::Schema& schema, EventGating gating = {});

  // Adds an event. Throws std::invalid_argument naming the field and value if the event does not
  // fit the shape (cause, belief size or sum, mode, effect, confidence outside [0, 1]).
  void add(const semantics::Event& event);
  void add(const std::vector<semantics::Event>& events);
  // Removes an event added before. Throws std::invalid_argument if no such event was added.
  void remove(const semantics::Event& event);
  void clear();
  // Throws std::invalid_argument, as add() would, if the event does not fit the shape.
  void check(const semantics::Event& event) const;

  int num_causes() const { return num_causes_; }
  int num_modes() const { return num_modes_; }
  int num_effects() const { return num_effects_; }
  const EventGating& gating() const { return gating_; }

  // Total weight / number of used one-hot events with this pattern; mode, effect -1 for "not
  // reported".
  double count(int cause, int mode, int effect) const { return weight_[cell(cause, mode, effect)]; }
  std::uint32_t events_in(int cause, int mode, int effect) const {
    return events_[cell(cause, mode, effect)];
  }
  // Used events whose belief is not one-hot, one pattern per distinct (belief, mode, effect), in
  // no particular order.
  const std::vector<BeliefPattern>& belief_patterns() const { return beliefs_; }

  std::size_t num_events() const { return num_events_; }          // added, used or not
  std::size_t num_gated_out() const { return num_gated_out_; }    // confidence < tau_conf
  std::size_t num_used() const { return num_events_ - num_gated_out_; }
  std::size_t num_uninformative() const { return num_uninformative_; }  // used, nothing reported
  std::size_t num_belief_events() const { return num_belief_events_; }

  // Audits of the used events (semantics::Event::confirmed_mode / confirmed_effect): how many
  // reported a mode that an audit confirmed or corrected, and how many of those reports agreed
  // with the audit; likewise for effects. What the diagnostic's accuracy is estimated from
  // (solvers/accuracy.hpp); the data term itself does not use the audits.
  struct Audits {
    std::size_t modes = 0, modes_agreeing = 0;
    std::size_t effects = 0, effects_agreeing = 0;
  };
  const Audits& audits() const { return audits_; }

 private:
  std::size_t cell(int cause, int mode, int effect) const {
    return (static_cast<std::size_t>(cause) * (num_modes_ + 1) + (mode + 1)) * (num_effects_ + 1) +
           (effect + 1);
  }
  // Belief patterns are found through an open-addressing table of indices into beliefs_ + 1
  // (0: empty slot), keyed by a hash of (mode, effect, belief): no allocation to look one up.
  static std::uint64_t hash_of(const semantics::Event& event);
  static bool same(const BeliefPattern& pattern, const semantics::Event& event);
  // Slot holding the pattern of `event`, or the empty slot where it would go.
  std::size_t find_slot(const semantics::Event& event, std::uint64_t hash) const;
  std::size_t slot_of_index(std::size_t index) const;
  void insert_slot(std::size_t index);
  void erase_slot(std::size_t slot);
  // The cause of a one-hot belief, else -1.
  int one_hot_cause(const semantics::Event& event) const;

  int num_causes_ = 0, num_modes_ = 0, num_effects_ = 0;
  EventGating gating_;
  std::vector<double> weight_;
  std::vector<std::uint32_t> events_;
  std::vector<BeliefPattern> beliefs_;
  std::vector<std::uint64_t> belief_hashes_;  // per pattern
  std::vector<std::uint32_t> slots_;          // size a power of 2, at most half full
  std::size_t num_events_ = 0, num_gated_out_ = 0, num_uninformative_ = 0;
  std::size_t num_belief_events_ = 0;
  Audits audits_;
};

// Statistics of `events` under the schema's shape.
EventStatistics aggregate(const std::vector<semantics::Event>& events,
                          const semantics::Schema& schema, const EventGating& gating = {});

}  // namespace fmea::solvers
