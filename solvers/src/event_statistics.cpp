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
  if (e.confirmed_mode >= num_modes_ || e.confirmed_mode < -1) {
    bad("confirmed_mode " + std::to_string(e.confirmed_mode) + " is outside [-1, " +
        std::to_string(num_modes_) + ")");
  }
  if (e.confirmed_effect >= num_effects_ || e.confirmed_effect < -1) {
    bad("confirmed_effect " + std::to_string(e.confirmed_effect) + " is outside [-1, " +
        std::to_string(num_effects_) + ")");
  }
}

namespace {

// Adds (step +1) or removes (step -1) a used event's audits.
void count_audits(const Event& e, long long step, EventStatistics::Audits* a) {
  auto apply = [step](std::size_t* n, bool yes) {
    if (yes) *n = static_cast<std::size_t>(static_cast<long long>(*n) + step);
  };
  const bool mode = e.mode >= 0 && e.confirmed_mode >= 0;
  const bool effect = e.effect >= 0 && e.confirmed_effect >= 0;
  apply(&a->modes, mode);
  apply(&a->modes_agreeing, mode && e.mode == e.confirmed_mode);
  apply(&a->effects, effect);
  apply(&a->effects_agreeing, effect && e.effect == e.confirmed_effect);
}

}  // namespace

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

std::uint64_t EventStatistics::hash_of(const Event& e) {
  // FNV-1a over the bytes of mode, effect and each (cause, p) with p > 0.
  std::uint64_t h = 1469598103934665603ull;
  auto mix = [&h](const void* data, std::size_t n) {
    const auto* bytes = static_cast<const unsigned char*>(data);
    for (std::size_t i = 0; i < n; ++i) h = (h ^ bytes[i]) * 1099511628211ull;
  };
  mix(&e.mode, sizeof e.mode);
  mix(&e.effect, sizeof e.effect);
  for (Eigen::Index c = 0; c < e.cause_belief.size(); ++c) {
    const double p = e.cause_belief[c];
    if (!(p > 0.0)) continue;
    const int k = static_cast<int>(c);
    mix(&k, sizeof k);
    mix(&p, sizeof p);
  }
  return h;
}

bool EventStatistics::same(const BeliefPattern& p, const Event& e) {
  if (p.mode != e.mode || p.effect != e.effect) return false;
  std::size_t k = 0;
  for (Eigen::Index c = 0; c < e.cause_belief.size(); ++c) {
    const double b = e.cause_belief[c];
    if (!(b > 0.0)) continue;
    if (k == p.belief.size() || p.belief[k].first != c || p.belief[k].second != b) return false;
    ++k;
  }
  return k == p.belief.size();
}

std::size_t EventStatistics::find_slot(const Event& e, std::uint64_t hash) const {
  const std::size_t mask = slots_.size() - 1;
  std::size_t i = hash & mask;
  while (slots_[i] != 0) {
    const std::size_t p = slots_[i] - 1;
    if (belief_hashes_[p] == hash && same(beliefs_[p], e)) return i;
    i = (i + 1) & mask;
  }
  return i;
}

std::size_t EventStatistics::slot_of_index(std::size_t index) const {
  const std::size_t mask = slots_.size() - 1;
  std::size_t i = belief_hashes_[index] & mask;
  while (slots_[i] != index + 1) i = (i + 1) & mask;
  return i;
}

void EventStatistics::insert_slot(std::size_t index) {
  auto place = [this](std::size_t p) {
    const std::size_t mask = slots_.size() - 1;
    std::size_t i = belief_hashes_[p] & mask;
    while (slots_[i] != 0) i = (i + 1) & mask;
    slots_[i] = static_cast<std::uint32_t>(p + 1);
  };
  if (2 * beliefs_.size() > slots_.size()) {
    slots_.assign(std::max<std::size_t>(64, 2 * slots_.size()), 0);
    for (std::size_t p = 0; p < beliefs_.size(); ++p) place(p);
    return;
  }
  place(index);
}

void EventStatistics::erase_slot(std::size_t hole) {
  // Backward-shift deletion keeps every probe sequence unbroken without tombstones.
  const std::size_t mask = slots_.size() - 1;
  slots_[hole] = 0;
  for (std::size_t j = (hole + 1) & mask; slots_[j] != 0; j = (j + 1) & mask) {
    const std::size_t home = belief_hashes_[slots_[j] - 1] & mask;
    // The entry at j may move to the hole unless its home lies cyclically in (hole, j].
    const bool stays = hole <= j ? (home > hole && home <= j) : (home > hole || home <= j);
    if (stays) continue;
    slots_[hole] = slots_[j];
    slots_[j] = 0;
    hole = j;
  }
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
  count_audits(e, +1, &audits_);
  const int c = one_hot_cause(e);
  if (c >= 0) {
    const std::size_t i = cell(c, e.mode, e.effect);
    weight_[i] += w;
    ++events_[i];
  } else {
    const std::uint64_t hash = hash_of(e);
    std::size_t index = 0;
    const std::size_t slot = slots_.empty() ? 0 : find_slot(e, hash);
    if (!slots_.empty() && slots_[slot] != 0) {
      index = slots_[slot] - 1;
    } else {
      index = beliefs_.size();
      BeliefPattern fresh;
      for (int c = 0; c < num_causes_; ++c) {
        if (e.cause_belief[c] > 0.0) fresh.belief.emplace_back(c, e.cause_belief[c]);
      }
      fresh.mode = e.mode;
      fresh.effect = e.effect;
      beliefs_.push_back(std::move(fresh));
      belief_hashes_.push_back(hash);
      insert_slot(index);
    }
    BeliefPattern& p = beliefs_[index];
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
    const std::size_t slot = slots_.empty() ? 0 : find_slot(e, hash_of(e));
    if (slots_.empty() || slots_[slot] == 0) not_added();
    const std::size_t i = slots_[slot] - 1;
    BeliefPattern& p = beliefs_[i];
    if (--p.events > 0) {
      p.weight -= w;
    } else {
      erase_slot(slot);
      const std::size_t last = beliefs_.size() - 1;
      if (i != last) {
        slots_[slot_of_index(last)] = static_cast<std::uint32_t>(i + 1);
        beliefs_[i] = std::move(beliefs_[last]);
        belief_hashes_[i] = belief_hashes_[last];
      }
      beliefs_.pop_back();
      belief_hashes_.pop_back();
    }
    --num_belief_events_;
  }
  count_audits(e, -1, &audits_);
  --num_events_;
}

void EventStatistics::clear() {
  std::fill(weight_.begin(), weight_.end(), 0.0);
  std::fill(events_.begin(), events_.end(), 0u);
  beliefs_.clear();
  belief_hashes_.clear();
  slots_.clear();
  num_events_ = num_gated_out_ = num_uninformative_ = num_belief_events_ = 0;
  audits_ = {};
}

EventStatistics aggregate(const std::vector<Event>& events, const semantics::Schema& schema,
                          const EventGating& gating) {
  EventStatistics s(schema, gating);
  s.add(events);
  return s;
}

}  // namespace fmea::solvers
