#include "fmea/semantics/events.hpp"

#include "fmea/semantics/json_io.hpp"

#include <nlohmann/json.hpp>

#include <climits>
#include <cmath>
#include <cstdint>
#include <sstream>
#include <stdexcept>

namespace fmea::semantics {
namespace {

using nlohmann::json;

// A bad line: the kind (for the counts) and the message.
struct BadLine {
  std::string kind;
  std::string message;
};

int optional_int(const json& obj, const char* key) {
  auto it = obj.find(key);
  if (it == obj.end() || it->is_null()) return -1;
  if (!it->is_number_integer()) throw BadLine{"bad field", std::string("\"") + key +
                                                               "\" must be an integer"};
  const bool in_range =
      it->is_number_unsigned()
          ? it->get<std::uint64_t>() <= static_cast<std::uint64_t>(INT_MAX)
          : it->get<std::int64_t>() >= INT_MIN && it->get<std::int64_t>() <= INT_MAX;
  if (!in_range) {
    throw BadLine{"bad field",
                  std::string("\"") + key + "\" = " + it->dump() + " is out of range"};
  }
  return it->get<int>();
}

int optional_id(const json& obj, const char* key, const std::vector<std::string>& ids,
                const char* kind) {
  auto it = obj.find(key);
  if (it == obj.end() || it->is_null()) return -1;
  if (!it->is_string()) {
    throw BadLine{"bad field", std::string("\"") + key + "\" must be a " + kind + " id or null"};
  }
  const auto& s = it->get_ref<const std::string&>();
  for (std::size_t i = 0; i < ids.size(); ++i) {
    if (ids[i] == s) return static_cast<int>(i);
  }
  throw BadLine{"unknown id", std::string("unknown ") + kind + " \"" + s + "\""};
}

Event parse_event(const std::string& line, const Schema& schema, double tol) {
  json j;
  try {
    j = json::parse(line);
  } catch (const json::parse_error& e) {
    std::string msg = e.what();
    if (auto pos = msg.find(": "); pos != std::string::npos) msg = msg.substr(pos + 2);
    throw BadLine{"malformed JSON", "malformed JSON: " + msg};
  } catch (const json::exception& e) {
    // A number too large for a double ("1e400") is an out_of_range error, not a parse_error.
    std::string msg = e.what();
    if (auto pos = msg.find("] "); pos != std::string::npos) msg = msg.substr(pos + 2);
    throw BadLine{"malformed JSON", "malformed JSON: " + msg};
  }
  if (!j.is_object()) throw BadLine{"malformed JSON", "expected a JSON object"};
  Event ev;
  ev.episode = optional_int(j, "episode");
  ev.t = optional_int(j, "t");
  ev.agent = optional_int(j, "agent");
  ev.cause = optional_id(j, "cause", schema.cause_ids, "cause");
  if (auto it = j.find("cause_belief"); it != j.end() && !it->is_null()) {
    if (ev.cause >= 0) throw BadLine{"bad field", "give \"cause\" or \"cause_belief\", not both"};
    if (!it->is_object()) throw BadLine{"bad belief", "\"cause_belief\" must be {\"id\": p, ...}"};
    ev.cause_belief = Vector::Zero(schema.num_causes());
    for (const auto& [id, p] : it->items()) {
      auto c = schema.cause_index(id);
      if (!c) throw BadLine{"unknown id", "unknown cause \"" + id + "\" in cause_belief"};
      if (!p.is_number() || p.get<double>() < 0.0 || !std::isfinite(p.get<double>())) {
        throw BadLine{"bad belief", "cause_belief[\"" + id + "\"] must be a number >= 0"};
      }
      ev.cause_belief[*c] = p.get<double>();
    }
    const double sum = ev.cause_belief.sum();
    if (!(std::abs(sum - 1.0) <= tol)) {
      std::ostringstream o;
      o << "cause_belief sums to " << sum << ", expected 1";
      throw BadLine{"bad belief", o.str()};
    }
  }
  if (ev.cause < 0 && ev.cause_belief.size() == 0) {
    throw BadLine{"no cause", "no \"cause\" and no \"cause_belief\""};
  }
  ev.mode = optional_id(j, "mode", schema.mode_ids, "mode");
  ev.effect = optional_id(j, "effect", schema.effect_ids, "effect");
  if (auto it = j.find("confidence"); it != j.end() && !it->is_null()) {
    if (!it->is_number()) throw BadLine{"bad confidence", "\"confidence\" must be a number"};
    ev.confidence = it->get<double>();
    if (!(ev.confidence >= 0.0 && ev.confidence <= 1.0)) {
      std::ostringstream o;
      o << "confidence " << ev.confidence << " is outside [0, 1]";
      throw BadLine{"bad confidence", o.str()};
    }
  }
  return ev;
}

}  // namespace

bool Event::operator==(const Event& o) const {
  return episode == o.episode && t == o.t && agent == o.agent && cause == o.cause &&
         cause_belief.size() == o.cause_belief.size() &&
         (cause_belief.size() == 0 || cause_belief == o.cause_belief) && mode == o.mode &&
         effect == o.effect && confidence == o.confidence;
}

std::string format_event(const Schema& schema, const Event& e) {
  json j = json::object();
  if (e.episode >= 0) j["episode"] = e.episode;
  if (e.t >= 0) j["t"] = e.t;
  if (e.agent >= 0) j["agent"] = e.agent;
  if (e.cause >= 0) {
    j["cause"] = schema.cause_ids.at(e.cause);
  } else {
    json b = json::object();
    for (Eigen::Index c = 0; c < e.cause_belief.size(); ++c) {
      if (e.cause_belief[c] != 0.0) b[schema.cause_ids.at(c)] = e.cause_belief[c];
    }
    j["cause_belief"] = std::move(b);
  }
  j["mode"] = e.mode >= 0 ? json(schema.mode_ids.at(e.mode)) : json(nullptr);
  j["effect"] = e.effect >= 0 ? json(schema.effect_ids.at(e.effect)) : json(nullptr);
  j["confidence"] = e.confidence;
  return j.dump();
}

EventLog parse_event_log(const std::string& text, const Schema& schema,
                         const EventLogOptions& options, const std::string& source) {
  EventLog log;
  std::size_t line_no = 0;
  std::size_t pos = 0;
  std::string line;
  while (pos < text.size()) {
    std::size_t end = text.find('\n', pos);
    if (end == std::string::npos) end = text.size();
    line.assign(text, pos, end - pos);
    pos = end + 1;
    ++line_no;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    ++log.lines_read;
    try {
      log.events.push_back(parse_event(line, schema, options.belief_tolerance));
    } catch (const BadLine& bad) {
      const std::string msg = source + ":" + std::to_string(line_no) + ": " + bad.message;
      if (!options.skip_bad) throw std::runtime_error(msg);
      ++log.bad_lines;
      ++log.bad_by_kind[bad.kind];
      if (log.first_errors.size() < 10) log.first_errors.push_back(msg);
    }
  }
  return log;
}

EventLog load_event_log(const std::string& path, const Schema& schema,
                        const EventLogOptions& options) {
  return parse_event_log(read_file(path), schema, options, path);
}

void save_event_log(const std::string& path, const Schema& schema,
                    const std::vector<Event>& events) {
  std::string out;
  out.reserve(events.size() * 110);
  for (const auto& e : events) {
    out += format_event(schema, e);
    out += '\n';
  }
  write_file_atomic(path, out);
}

bool DiagnosticModel::is_valid(std::string* error) const {
  auto prob = [&](double x, const char* name) {
    if (!(x >= 0.0 && x <= 1.0)) {
      std::ostringstream o;
      o << name << " = " << x << " must be in [0, 1]";
      *error = o.str();
      return false;
    }
    return true;
  };
  return prob(mode_accuracy, "mode_accuracy") && prob(effect_accuracy, "effect_accuracy") &&
         prob(correct_confidence_low, "correct_confidence_low") &&
         prob(wrong_confidence_high, "wrong_confidence_high") &&
         prob(mode_observed, "mode_observed") && prob(effect_observed, "effect_observed");
}

namespace {

int draw_row(const Matrix& w, int row, std::mt19937_64& rng) {
  const double u = std::uniform_real_distribution<double>(0.0, 1.0)(rng);
  double acc = 0.0;
  const int n = static_cast<int>(w.cols());
  int last = 0;
  for (int k = 0; k < n; ++k) {
    if (w(row, k) <= 0.0) continue;
    last = k;
    acc += w(row, k);
    if (u < acc) return k;
  }
  return last;  // rounding: the row sums to 1 - epsilon
}

}  // namespace

FailureSample sample_failure(const Tables& truth, int cause, const DiagnosticModel& d,
                             std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  FailureSample s;
  s.true_mode = draw_row(truth.w_cm, cause, rng);
  s.true_effect = draw_row(truth.w_me, s.true_mode, rng);
  s.event.cause = cause;
  bool correct = true;
  int mode = s.true_mode;
  if (u(rng) >= d.mode_accuracy) {
    mode = std::uniform_int_distribution<int>(0, truth.num_modes() - 1)(rng);
    correct = correct && mode == s.true_mode;
  }
  int effect = s.true_effect;
  if (u(rng) >= d.effect_accuracy) {
    effect = std::uniform_int_distribution<int>(0, truth.num_effects() - 1)(rng);
    correct = correct && effect == s.true_effect;
  }
  s.event.mode = u(rng) < d.mode_observed ? mode : -1;
  s.event.effect = u(rng) < d.effect_observed ? effect : -1;
  s.event.confidence = correct ? d.correct_confidence_low + (1.0 - d.correct_confidence_low) * u(rng)
                               : d.wrong_confidence_high * u(rng);
  return s;
}

std::vector<Event> simulate_events(const Tables& truth, std::size_t n, std::uint64_t seed,
                                   const DiagnosticModel& diagnostic, const Vector& cause_weights) {
  std::string error;
  if (!diagnostic.is_valid(&error)) throw std::invalid_argument("diagnostic model: " + error);
  std::mt19937_64 rng(seed);
  std::vector<double> w(truth.num_causes(), 1.0);
  if (cause_weights.size() > 0) {
    if (cause_weights.size() != truth.num_causes()) {
      throw std::invalid_argument("cause_weights has " + std::to_string(cause_weights.size()) +
                                  " entries, expected " + std::to_string(truth.num_causes()));
    }
    for (int c = 0; c < truth.num_causes(); ++c) w[c] = cause_weights[c];
  }
  std::discrete_distribution<int> pick(w.begin(), w.end());
  std::vector<Event> events;
  events.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    FailureSample s = sample_failure(truth, pick(rng), diagnostic, rng);
    s.event.t = static_cast<int>(i);
    events.push_back(std::move(s.event));
  }
  return events;
}

}  // namespace fmea::semantics
