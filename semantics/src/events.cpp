#include "fmea/semantics/events.hpp"

#include "fmea/semantics/json_io.hpp"
#include "fmea/semantics/strict_json.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <charconv>
#include <climits>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <string_view>

namespace fmea::semantics {
namespace {

using nlohmann::json;

// An event line is flat (a belief object at most): 8 levels is generous. A belief over 100k causes
// is a few MB, so a line may be long, but not unbounded: a file without line breaks must not be
// read into memory whole.
constexpr StrictJsonLimits kEventLineLimits{8, std::size_t{64} << 20};

// A bad line: the kind (for the counts) and the message.
struct BadLine {
  std::string kind;
  std::string message;
};

int optional_int(const json& obj, const char* key) {
  auto it = obj.find(key);
  if (it == obj.end() || it->is_null()) return -1;
  if (!it->is_number_integer()) {
    throw BadLine{"bad field", std::string("\"") + key + "\" must be an integer >= 0 or null"};
  }
  // Absent is -1 inside an Event: a negative value would read as absent (and write back as
  // nothing), so it is refused.
  const bool in_range =
      it->is_number_unsigned()
          ? it->get<std::uint64_t>() <= static_cast<std::uint64_t>(INT_MAX)
          : it->get<std::int64_t>() >= 0 && it->get<std::int64_t>() <= INT_MAX;
  if (!in_range) {
    throw BadLine{"bad field", std::string("\"") + key + "\" = " + it->dump() +
                                   " is out of range (0 to " + std::to_string(INT_MAX) + ")"};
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
    // Positions are reported by the caller as file:line; the column comes from the parser.
    j = parse_json_strict(line, "column", kEventLineLimits);
  } catch (const JsonInputError& e) {
    std::string msg = e.what();
    // "column:1:17: problem" -> "problem (column 17)"
    const auto first = msg.find(':'), second = msg.find(':', first + 1),
               third = msg.find(": ", second + 1);
    if (second != std::string::npos && third != std::string::npos) {
      msg = msg.substr(third + 2) + " (column " + msg.substr(second + 1, third - second - 1) + ")";
    }
    const bool duplicate = msg.rfind("duplicate key", 0) == 0;
    throw BadLine{duplicate ? "duplicate key" : "malformed JSON", msg};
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
  ev.confirmed_mode = optional_id(j, "confirmed_mode", schema.mode_ids, "mode");
  ev.confirmed_effect = optional_id(j, "confirmed_effect", schema.effect_ids, "effect");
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

// ---------------------------------------------------------------------------------------------
// Fast path. Logs are long and their lines flat, so most lines are read by a scanner made for this
// schema. It accepts a line only when it can prove the line valid and every construct in it is one
// it handles exactly as the JSON parser does: no escapes or non-ASCII bytes in strings, no nested
// values under unknown keys, no repeated keys, integers within int. Anything else, and every bad
// line, returns false and goes through parse_event() above, so results and error messages are
// those of the full parser.

class IdIndex {
 public:
  explicit IdIndex(const std::vector<std::string>& ids) {
    for (std::size_t i = 0; i < ids.size(); ++i) ids_.emplace_back(ids[i]);
  }
  int find(std::string_view s) const {
    for (std::size_t i = 0; i < ids_.size(); ++i) {
      if (ids_[i].size() == s.size() && ids_[i] == s) return static_cast<int>(i);
    }
    return -1;
  }

 private:
  std::vector<std::string_view> ids_;
};

struct SchemaIndex {
  explicit SchemaIndex(const Schema& schema)
      : causes(schema.cause_ids), modes(schema.mode_ids), effects(schema.effect_ids),
        num_causes(schema.num_causes()) {}
  IdIndex causes, modes, effects;
  int num_causes;
};

class Scanner {
 public:
  explicit Scanner(std::string_view text) : p_(text.data()), end_(text.data() + text.size()) {}

  void skip_ws() {
    while (p_ < end_ && (*p_ == ' ' || *p_ == '\t' || *p_ == '\r' || *p_ == '\n')) ++p_;
  }
  bool at_end() const { return p_ == end_; }
  bool consume(char c) {
    if (p_ < end_ && *p_ == c) {
      ++p_;
      return true;
    }
    return false;
  }
  bool peek(char c) const { return p_ < end_ && *p_ == c; }

  // A string without escapes, control or non-ASCII bytes; the opening quote is next.
  bool plain_string(std::string_view* out) {
    if (!consume('"')) return false;
    const char* start = p_;
    while (p_ < end_) {
      const auto c = static_cast<unsigned char>(*p_);
      if (c == '"') {
        *out = std::string_view(start, static_cast<std::size_t>(p_ - start));
        ++p_;
        return true;
      }
      if (c == '\\' || c < 0x20 || c >= 0x80) return false;
      ++p_;
    }
    return false;
  }

  bool literal(std::string_view word) {
    if (static_cast<std::size_t>(end_ - p_) < word.size() ||
        std::string_view(p_, word.size()) != word) {
      return false;
    }
    p_ += word.size();
    return true;
  }

  // A number token in strict JSON grammar. `is_integer`: no fraction and no exponent, which is how
  // the JSON parser decides between integer and floating-point numbers.
  bool number(std::string_view* token, bool* is_integer) {
    const char* start = p_;
    consume('-');
    if (consume('0')) {
    } else if (p_ < end_ && *p_ >= '1' && *p_ <= '9') {
      while (p_ < end_ && *p_ >= '0' && *p_ <= '9') ++p_;
    } else {
      return false;
    }
    *is_integer = true;
    if (consume('.')) {
      *is_integer = false;
      if (!digits()) return false;
    }
    if (p_ < end_ && (*p_ == 'e' || *p_ == 'E')) {
      ++p_;
      *is_integer = false;
      if (!consume('+')) consume('-');
      if (!digits()) return false;
    }
    *token = std::string_view(start, static_cast<std::size_t>(p_ - start));
    return true;
  }

 private:
  bool digits() {
    const char* start = p_;
    while (p_ < end_ && *p_ >= '0' && *p_ <= '9') ++p_;
    return p_ > start;
  }

  const char* p_;
  const char* end_;
};

bool to_double(std::string_view token, bool is_integer, double* out) {
  if (is_integer) {
    // The JSON parser stores integer tokens as 64-bit integers and converts them on request.
    std::int64_t v = 0;
    auto [ptr, ec] = std::from_chars(token.data(), token.data() + token.size(), v);
    if (ec != std::errc() || ptr != token.data() + token.size()) return false;
    *out = static_cast<double>(v);
    return true;
  }
  auto [ptr, ec] = std::from_chars(token.data(), token.data() + token.size(), *out);
  return ec == std::errc() && ptr == token.data() + token.size() && std::isfinite(*out);
}

// An integer field ("episode", "t", "agent"): an integer token in 0..INT_MAX, or null.
bool scan_int_field(Scanner& s, int* out) {
  if (s.literal("null")) {
    *out = -1;
    return true;
  }
  std::string_view token;
  bool is_integer = false;
  if (!s.number(&token, &is_integer) || !is_integer) return false;
  long long v = 0;
  auto [ptr, ec] = std::from_chars(token.data(), token.data() + token.size(), v);
  if (ec != std::errc() || ptr != token.data() + token.size() || v < 0 || v > INT_MAX) {
    return false;
  }
  *out = static_cast<int>(v);
  return true;
}

// An id field: a known id or null.
bool scan_id_field(Scanner& s, const IdIndex& ids, int* out) {
  if (s.literal("null")) {
    *out = -1;
    return true;
  }
  std::string_view id;
  if (!s.plain_string(&id)) return false;
  *out = ids.find(id);
  return *out >= 0;
}

bool scan_number_field(Scanner& s, double* out, bool* is_null) {
  *is_null = s.literal("null");
  if (*is_null) return true;
  std::string_view token;
  bool is_integer = false;
  return s.number(&token, &is_integer) && to_double(token, is_integer, out);
}

// {"id": p, ...} with known ids, each once, p >= 0.
bool scan_belief(Scanner& s, const SchemaIndex& index, Vector* belief) {
  if (!s.consume('{')) return false;
  *belief = Vector::Zero(index.num_causes);
  std::uint64_t seen = 0;
  s.skip_ws();
  if (s.consume('}')) return true;
  for (;;) {
    std::string_view id;
    if (!s.plain_string(&id)) return false;
    const int c = index.causes.find(id);
    if (c < 0 || c >= 64 || (seen >> c & 1u)) return false;
    seen |= std::uint64_t{1} << c;
    s.skip_ws();
    if (!s.consume(':')) return false;
    s.skip_ws();
    double p = 0.0;
    bool is_null = false;
    if (!scan_number_field(s, &p, &is_null) || is_null || !(p >= 0.0)) return false;
    (*belief)[c] = p;
    s.skip_ws();
    if (s.consume('}')) return true;
    if (!s.consume(',')) return false;
    s.skip_ws();
  }
}

bool parse_event_fast(std::string_view line, const SchemaIndex& index, double tol, Event* ev) {
  enum Key : unsigned {
    kEpisode = 1u << 0, kT = 1u << 1, kAgent = 1u << 2, kCause = 1u << 3, kBelief = 1u << 4,
    kMode = 1u << 5, kEffect = 1u << 6, kConfidence = 1u << 7, kConfirmedMode = 1u << 8,
    kConfirmedEffect = 1u << 9,
  };
  Scanner s(line);
  s.skip_ws();
  if (!s.consume('{')) return false;
  s.skip_ws();
  if (s.consume('}')) return false;  // no cause: an error, reported by the full parser
  unsigned seen = 0;
  bool belief_given = false;
  for (;;) {
    std::string_view key;
    if (!s.plain_string(&key)) return false;
    s.skip_ws();
    if (!s.consume(':')) return false;
    s.skip_ws();
    unsigned bit = 0;
    bool ok = false;
    if (key == "cause") {
      bit = kCause;
      ok = scan_id_field(s, index.causes, &ev->cause);
    } else if (key == "mode") {
      bit = kMode;
      ok = scan_id_field(s, index.modes, &ev->mode);
    } else if (key == "effect") {
      bit = kEffect;
      ok = scan_id_field(s, index.effects, &ev->effect);
    } else if (key == "confirmed_mode") {
      bit = kConfirmedMode;
      ok = scan_id_field(s, index.modes, &ev->confirmed_mode);
    } else if (key == "confirmed_effect") {
      bit = kConfirmedEffect;
      ok = scan_id_field(s, index.effects, &ev->confirmed_effect);
    } else if (key == "confidence") {
      bit = kConfidence;
      bool is_null = false;
      ok = scan_number_field(s, &ev->confidence, &is_null);
      if (is_null) ev->confidence = 1.0;
    } else if (key == "t") {
      bit = kT;
      ok = scan_int_field(s, &ev->t);
    } else if (key == "episode") {
      bit = kEpisode;
      ok = scan_int_field(s, &ev->episode);
    } else if (key == "agent") {
      bit = kAgent;
      ok = scan_int_field(s, &ev->agent);
    } else if (key == "cause_belief") {
      bit = kBelief;
      belief_given = !s.literal("null");
      ok = !belief_given || scan_belief(s, index, &ev->cause_belief);
    } else {
      // An unknown key goes to the full parser, which can tell a repeated one.
      return false;
    }
    if (!ok || (seen & bit)) return false;
    seen |= bit;
    s.skip_ws();
    if (s.consume('}')) break;
    if (!s.consume(',')) return false;
    s.skip_ws();
  }
  s.skip_ws();
  if (!s.at_end()) return false;
  if (belief_given) {
    if (ev->cause >= 0) return false;
    if (!(std::abs(ev->cause_belief.sum() - 1.0) <= tol)) return false;
  } else {
    ev->cause_belief = Vector();
    if (ev->cause < 0) return false;
  }
  return ev->confidence >= 0.0 && ev->confidence <= 1.0;
}

}  // namespace

bool Event::operator==(const Event& o) const {
  return episode == o.episode && t == o.t && agent == o.agent && cause == o.cause &&
         cause_belief.size() == o.cause_belief.size() &&
         (cause_belief.size() == 0 || cause_belief == o.cause_belief) && mode == o.mode &&
         effect == o.effect && confidence == o.confidence && confirmed_mode == o.confirmed_mode &&
         confirmed_effect == o.confirmed_effect;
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
  // Only audited events carry the audit's finding (older readers ignore the keys).
  if (e.confirmed_mode >= 0) j["confirmed_mode"] = schema.mode_ids.at(e.confirmed_mode);
  if (e.confirmed_effect >= 0) j["confirmed_effect"] = schema.effect_ids.at(e.confirmed_effect);
  return j.dump();
}

namespace {

// The line loop shared by parse_event_log and load_event_log: numbers lines, skips blank ones,
// reads each through the fast scanner or the full parser, and records or throws bad lines.
class LineReader {
 public:
  LineReader(const Schema& schema, const EventLogOptions& options, const std::string& source,
             EventLog* log)
      : schema_(schema), index_(schema), options_(options), source_(source), log_(log) {}

  void read(std::string_view line) {
    ++line_no_;
    if (line.find_first_not_of(" \t\r") == std::string_view::npos) return;
    ++log_->lines_read;
    Event fast;
    if (parse_event_fast(line, index_, options_.belief_tolerance, &fast)) {
      log_->events.push_back(std::move(fast));
      return;
    }
    try {
      log_->events.push_back(parse_event(std::string(line), schema_, options_.belief_tolerance));
    } catch (const BadLine& bad) {
      const std::string msg = source_ + ":" + std::to_string(line_no_) + ": " + bad.message;
      if (!options_.skip_bad) throw std::runtime_error(msg);
      ++log_->bad_lines;
      ++log_->bad_by_kind[bad.kind];
      if (log_->first_errors.size() < 10) log_->first_errors.push_back(msg);
    }
  }

  std::size_t next_line_number() const { return line_no_ + 1; }

  // Every line of `text` but a last one without '\n', which is returned.
  std::string_view read_lines(std::string_view text) {
    std::size_t pos = 0;
    for (std::size_t end; (end = text.find('\n', pos)) != std::string_view::npos; pos = end + 1) {
      read(text.substr(pos, end - pos));
    }
    return text.substr(pos);
  }

 private:
  const Schema& schema_;
  const SchemaIndex index_;
  const EventLogOptions& options_;
  const std::string& source_;
  EventLog* log_;
  std::size_t line_no_ = 0;
};

struct FileCloser {
  void operator()(std::FILE* f) const { std::fclose(f); }
};

void require_valid(const EventLogOptions& options) {
  if (std::string error; !options.is_valid(&error)) {
    throw std::invalid_argument("invalid EventLogOptions: " + error);
  }
}

}  // namespace

bool EventLogOptions::is_valid(std::string* error) const {
  return is_valid_tolerance(belief_tolerance, "belief_tolerance", error);
}

EventLog parse_event_log(const std::string& text, const Schema& schema,
                         const EventLogOptions& options, const std::string& source) {
  require_valid(options);
  EventLog log;
  log.events.reserve(static_cast<std::size_t>(std::count(text.begin(), text.end(), '\n')) + 1);
  LineReader reader(schema, options, source, &log);
  const std::string_view rest = reader.read_lines(text);
  if (!rest.empty()) reader.read(rest);
  return log;
}

EventLog load_event_log(const std::string& path, const Schema& schema,
                        const EventLogOptions& options) {
  require_valid(options);
  // Read in chunks rather than the whole file at once: fresh pages are what a large log costs
  // most (on some VMs a page fault is ~15 us, more than parsing the 40 lines it holds).
  require_regular_file(path);  // /dev/zero or a FIFO would be read forever
  std::unique_ptr<std::FILE, FileCloser> file(std::fopen(path.c_str(), "rb"));
  if (!file) throw std::runtime_error(path + ": cannot open file (" + std::strerror(errno) + ")");
  EventLog log;
  std::error_code ec;
  const auto size = std::filesystem::file_size(path, ec);
  // Lines are rarely under 48 bytes; reserved but untouched memory costs nothing.
  if (!ec) log.events.reserve(static_cast<std::size_t>(size / 48) + 1);
  LineReader reader(schema, options, path, &log);
  constexpr std::size_t kChunk = 1 << 20;
  std::string buffer(kChunk, '\0');
  std::size_t carried = 0;  // bytes of an unfinished line at the start of buffer
  for (;;) {
    if (carried > kEventLineLimits.max_bytes) {
      throw std::runtime_error(path + ":" + std::to_string(reader.next_line_number()) +
                               ": line longer than " +
                               std::to_string(kEventLineLimits.max_bytes) +
                               " bytes (one event is one JSON line)");
    }
    if (carried == buffer.size()) buffer.resize(2 * buffer.size());
    const std::size_t got = std::fread(buffer.data() + carried, 1, buffer.size() - carried, file.get());
    if (got == 0) {
      if (std::ferror(file.get())) {
        throw std::runtime_error(path + ": cannot read file (" + std::strerror(errno) + ")");
      }
      break;
    }
    const std::string_view rest =
        reader.read_lines(std::string_view(buffer.data(), carried + got));
    carried = rest.size();
    std::memmove(buffer.data(), rest.data(), carried);
  }
  if (carried > 0) reader.read(std::string_view(buffer.data(), carried));
  return log;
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
         prob(mode_observed, "mode_observed") && prob(effect_observed, "effect_observed") &&
         prob(audit_fraction, "audit_fraction");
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
    for (int c = 0; c < truth.num_causes(); ++c) {
      w[c] = cause_weights[c];
      if (!std::isfinite(w[c]) || w[c] < 0.0) {
        std::ostringstream o;
        o << "cause_weights[" << c << "] = " << w[c] << " must be finite and >= 0";
        throw std::invalid_argument(o.str());
      }
    }
    if (!(cause_weights.sum() > 0.0)) throw std::invalid_argument("cause_weights are all 0");
  }
  std::discrete_distribution<int> pick(w.begin(), w.end());
  // The audits from a generator of their own: the reports do not depend on audit_fraction.
  std::mt19937_64 audits(seed ^ 0x6a09e667f3bcc909ULL);
  std::bernoulli_distribution audited(diagnostic.audit_fraction);
  std::vector<Event> events;
  events.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    FailureSample s = sample_failure(truth, pick(rng), diagnostic, rng);
    s.event.t = static_cast<int>(i);
    if (diagnostic.audit_fraction > 0.0 && audited(audits)) {
      s.event.confirmed_mode = s.true_mode;
      s.event.confirmed_effect = s.true_effect;
    }
    events.push_back(std::move(s.event));
  }
  return events;
}

}  // namespace fmea::semantics
