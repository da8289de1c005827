#include "fmea/solvers/event_statistics.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace fmea::solvers {

using semantics::Event;

EventStatistics::EventStatistics(int num_causes, int num_modes, int num_effects,
                                 EventGating gating)
    : num_causes_(num_causes), num_modes_(num_modes), num_effects_(num_effects), gating_(gating) {
  if (num_causes < 0 || num_modes < 0 || num_effects < 0) {
    throw std::invalid_argument("EventStatistics: negative shape");
  }
  std::string error;
  if (!gating.is_valid(&error)) throw std::invalid_argument("EventStatistics: " + error);
  const std::size_t cells = static_cast<std::size_t>(num_causes) * (num_modes + 1) *
                            (num_effects + 1);
  weight_.assign(cells, 0.0);
  events_.assign(cells, 0);
}

EventStatistics::EventStatistics(const semantics::Schema& schema, EventGating gating)
    : EventStatistics(schema.num_causes(), schema.num_modes(), schema.num_effects(), gating) {}

void EventStatistics::check(const Event& e) const {
  auto bad = [](const std::string& what) { throw std::invalid_argument("event: " + what); };
  if (e.cause >= num_causes_ || e.cause < -1) {
    bad("cause " + std::to_string(e.cause) + " is outside [0, " + std::to_string(num_causes_) +
        ")");
  }
  if (e.cause < 0) {
    if (e.cause_belief.size() != num_causes_) {
      bad("no cause, and cause_belief has " + std::to_string(e.cause_belief.size()) +
          " entries, expected " + std::to_string(num_causes_));
    }
    double sum = 0.0;
    for (int c = 0; c < num_causes_; ++c) {
      const double p = e.cause_belief[c];
      if (!(p >= 0.0 && std::isfinite(p))) {
        std::ostringstream o;
        o << "cause_belief[" << c << "] = " << p << ", expected a probability";
        bad(o.str());
      }
      sum += p;
    }
    if (!(std::abs(sum - 1.0) <= 1e-6)) {
      std::ostringstream o;
      o << "cause_belief sums to " << sum << ", expected 1";
      bad(o.str());
    }
  }
  if (e.mode >= num_modes_ || e.mode < -1) {
    bad("mode " + std::to_string(e.mode) + " is outside [-1, " + std::to_string(num_modes_) + ")");
  }
  if (e.effect >= num_effects_ || e.effect < -1) {
    bad("effect " + std::to_string(e.effect) + " is outside [-1, " +
        std::to_string(num_effects_) + ")");
  }
  if (!(e.confidence >= 0.0 && e.confidence <= 1.0)) {
    std::ostringstream o;
    o << "confidence " << e.confidence << " is outside [0, 1]";
    bad(o.str());
  }
}

int EventStatistics::one_hot_cause(const Event& e) const {
  if (e.cause >= 0) return e.cause;
  int found = -1;
  for (int c = 0; c < num_causes_; ++c) {
    const double p = e.cause_belief[c];
    if (p == 0.0) continue;
    if (found >= 0 || p != 1.0) return -1;
    found = c;
  }
  return found;
}

BeliefPattern EventStatistics::pattern_of(const Event& e) const {
  BeliefPattern p;
  for (int c = 0; c < num_causes_; ++c) {
    if (e.cause_belief[c] > 0.0) p.belief.emplace_back(c, e.cause_belief[c]);
  }
  p.mode = e.mode;
  p.effect = e.effect;
  return p;
}

std::string EventStatistics::key_of(const BeliefPattern& p) {
  std::string key;
  key.reserve(2 * sizeof(int) + p.belief.size() * (sizeof(int) + sizeof(double)));
  auto put = [&key](const void* data, std::size_t n) {
    key.append(static_cast<const char*>(data), n);
  };
  put(&p.mode, sizeof p.mode);
  put(&p.effect, sizeof p.effect);
  for (const auto& [c, b] : p.belief) {
    put(&c, sizeof c);
    put(&b, sizeof b);
  }
  return key;
}

void EventStatistics::add(const Event& e) {
  check(e);
  ++num_events_;
  if (!(e.confidence >= gating_.tau_conf)) {
    ++num_gated_out_;
    return;
  }
  if (e.mode < 0 && e.effect < 0) {
    ++num_uninformative_;
    return;
  }
  const double w = gating_.weight_by_confidence ? e.confidence : 1.0;
  const int c = one_hot_cause(e);
  if (c >= 0) {
    const std::size_t i = cell(c, e.mode, e.effect);
    weight_[i] += w;
    ++events_[i];
  } else {
    BeliefPattern fresh = pattern_of(e);
    auto [it, inserted] = belief_index_.try_emplace(key_of(fresh), beliefs_.size());
    if (inserted) beliefs_.push_back(std::move(fresh));
    BeliefPattern& p = beliefs_[it->second];
    p.weight += w;
    ++p.events;
    ++num_belief_events_;
  }
}

void EventStatistics::add(const std::vector<Event>& events) {
  for (const Event& e : events) add(e);
}

void EventStatistics::remove(const Event& e) {
  check(e);
  auto not_added = [] {
    throw std::invalid_argument("EventStatistics::remove: the event was not added");
  };
  if (num_events_ == 0) not_added();
  if (!(e.confidence >= gating_.tau_conf)) {
    if (num_gated_out_ == 0) not_added();
    --num_gated_out_;
    --num_events_;
    return;
  }
  if (e.mode < 0 && e.effect < 0) {
    if (num_uninformative_ == 0) not_added();
    --num_uninformative_;
    --num_events_;
    return;
  }
  const double w = gating_.weight_by_confidence ? e.confidence : 1.0;
  const int c = one_hot_cause(e);
  if (c >= 0) {
    const std::size_t i = cell(c, e.mode, e.effect);
    if (events_[i] == 0) not_added();
    // Exact zero when the last event of a cell leaves, whatever the rounding of the weights.
    weight_[i] = --events_[i] == 0 ? 0.0 : weight_[i] - w;
  } else {
    const auto it = belief_index_.find(key_of(pattern_of(e)));
    if (it == belief_index_.end()) not_added();
    const std::size_t i = it->second;
    BeliefPattern& p = beliefs_[i];
    if (--p.events > 0) {
      p.weight -= w;
    } else {
      belief_index_.erase(it);
      if (i + 1 != beliefs_.size()) {
        beliefs_[i] = std::move(beliefs_.back());
        belief_index_[key_of(beliefs_[i])] = i;
      }
      beliefs_.pop_back();
    }
    --num_belief_events_;
  }
  --num_events_;
}

void EventStatistics::clear() {
  std::fill(weight_.begin(), weight_.end(), 0.0);
  std::fill(events_.begin(), events_.end(), 0u);
  beliefs_.clear();
  belief_index_.clear();
  num_events_ = num_gated_out_ = num_uninformative_ = num_belief_events_ = 0;
}

EventStatistics aggregate(const std::vector<Event>& events, const semantics::Schema& schema,
                          const EventGating& gating) {
  EventStatistics s(schema, gating);
  s.add(events);
  return s;
}

}  // namespace fmea::solvers
