#include "fmea/semantics/worksheet.hpp"

#include "fmea/semantics/csv.hpp"
#include "fmea/semantics/json_io.hpp"
#include "fmea/semantics/strict_json.hpp"
#include "fmea/semantics/suggest.hpp"
#include "preset_data.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <map>
#include <optional>
#include <stdexcept>
#include <unordered_map>

namespace fmea::semantics {
namespace {

using nlohmann::json;

constexpr std::size_t kMaxWorksheetBytes = std::size_t{64} << 20;

// Shortest text that reads back to the same double; "" for NaN (no value).
std::string number_text(double v) {
  if (std::isnan(v)) return "";
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

// ---- Rating scales ---------------------------------------------------------------------------

int nearest_level(const std::array<RatingScales::Level, 10>& levels, double x, bool geometric) {
  for (int r = 0; r < 9; ++r) {
    const double a = levels[r].value, b = levels[r + 1].value;
    const double boundary = !geometric ? 0.5 * (a + b) : a <= 0.0 ? 0.5 * b : std::sqrt(a * b);
    if (x < boundary) return r + 1;
  }
  return 10;
}

class ScalesReader {
 public:
  explicit ScalesReader(std::string source) : source_(std::move(source)) {}

  RatingScales read(const json& doc) {
    RatingScales s;
    s.source = source_;
    if (!doc.is_object()) {
      problem("top level", "must be an object, got " + describe_json(doc));
      throw GraphError(problems_);
    }
    static const std::vector<std::string> kKeys = {"format", "version", "name", "severity",
                                                   "occurrence", "detection", "action_priority"};
    for (const auto& [key, value] : doc.items()) {
      if (std::find(kKeys.begin(), kKeys.end(), key) == kKeys.end()) {
        problem("top level", "unknown key \"" + key + "\"");
      }
    }
    if (doc.value("format", json()) != "fmeanet-rating-scales") {
      problem("top level", "\"format\" must be \"fmeanet-rating-scales\"");
    }
    if (auto v = doc.find("version"); v == doc.end() || json_int_in(*v, 1, 1) != 1) {
      problem("top level", "\"version\" must be 1");
    }
    if (auto n = doc.find("name"); n != doc.end() && n->is_string()) s.name = n->get<std::string>();
    levels(doc, "severity", "value", &s.severity);
    levels(doc, "occurrence", "p", &s.occurrence);
    detection(doc, &s);
    priorities(doc, &s);
    if (!problems_.empty()) throw GraphError(problems_);
    return s;
  }

 private:
  void problem(const std::string& where, const std::string& what) {
    problems_.push_back(source_ + ": " + where + ": " + what);
  }

  // A list of ten {"rating", value_key, "meaning"?} objects, ratings 1..10 once each.
  const json* rating_list(const json& doc, const char* key) {
    auto it = doc.find(key);
    if (it == doc.end() || !it->is_array()) {
      problem(key, "missing, or not a list of {\"rating\": 1..10, ...} objects");
      return nullptr;
    }
    return &*it;
  }

  void levels(const json& doc, const char* key, const char* value_key,
              std::array<RatingScales::Level, 10>* out) {
    const json* list = rating_list(doc, key);
    if (!list) return;
    std::array<bool, 10> seen{};
    for (std::size_t i = 0; i < list->size(); ++i) {
      const json& l = (*list)[i];
      const std::string where = std::string(key) + "[" + std::to_string(i) + "]";
      const auto r = l.is_object() ? json_int_in(l.value("rating", json()), 1, 10) : std::nullopt;
      if (!r) {
        problem(where, "needs \"rating\": an integer 1..10");
        continue;
      }
      if (seen[*r - 1]) problem(where, "rating " + std::to_string(*r) + " given twice");
      seen[*r - 1] = true;
      const json v = l.value(value_key, json());
      if (!v.is_number() || !(v.get<double>() >= 0.0 && v.get<double>() <= 1.0)) {
        problem(where, std::string("\"") + value_key + "\" must be a number in [0, 1], got " +
                           describe_json(v));
        continue;
      }
      (*out)[*r - 1].value = v.get<double>();
      if (auto m = l.find("meaning"); m != l.end() && m->is_string()) {
        (*out)[*r - 1].meaning = m->get<std::string>();
      }
      for (const auto& [k, unused] : l.items()) {
        if (k != "rating" && k != value_key && k != "meaning") {
          problem(where, "unknown key \"" + k + "\"");
        }
      }
    }
    for (int r = 0; r < 10; ++r) {
      if (!seen[r]) problem(key, "no level for rating " + std::to_string(r + 1));
    }
    for (int r = 0; r + 1 < 10; ++r) {
      if (seen[r] && seen[r + 1] && !((*out)[r].value < (*out)[r + 1].value)) {
        problem(key, "values must increase with the rating: rating " + std::to_string(r + 1) +
                         " has " + number_text((*out)[r].value) + ", rating " +
                         std::to_string(r + 2) + " has " + number_text((*out)[r + 1].value));
      }
    }
  }

  void detection(const json& doc, RatingScales* s) {
    auto it = doc.find("detection");
    if (it == doc.end()) return;  // meanings only: optional
    if (!it->is_array()) {
      problem("detection", "must be a list of {\"rating\", \"meaning\"} objects");
      return;
    }
    for (std::size_t i = 0; i < it->size(); ++i) {
      const json& l = (*it)[i];
      const auto r = l.is_object() ? json_int_in(l.value("rating", json()), 1, 10) : std::nullopt;
      if (!r) {
        problem("detection[" + std::to_string(i) + "]", "needs \"rating\": an integer 1..10");
        continue;
      }
      if (auto m = l.find("meaning"); m != l.end() && m->is_string()) {
        s->detection[*r - 1] = m->get<std::string>();
      }
    }
  }

  // Rules {"severity": [lo, hi], "occurrence": [lo, hi], "detection": [lo, hi], "priority"},
  // the first that matches wins; every (S, O, D) must be matched.
  void priorities(const json& doc, RatingScales* s) {
    const json* list = rating_list(doc, "action_priority");
    if (!list) return;
    std::array<std::array<std::array<char, 10>, 10>, 10> ap{};
    for (std::size_t i = 0; i < list->size(); ++i) {
      const json& rule = (*list)[i];
      const std::string where = "action_priority[" + std::to_string(i) + "]";
      std::array<std::pair<int, int>, 3> ranges;
      bool ok = rule.is_object();
      const char* kRange[] = {"severity", "occurrence", "detection"};
      for (int k = 0; ok && k < 3; ++k) {
        const json r = rule.value(kRange[k], json());
        const auto lo = r.is_array() && r.size() == 2 ? json_int_in(r[0], 1, 10) : std::nullopt;
        const auto hi = r.is_array() && r.size() == 2 ? json_int_in(r[1], 1, 10) : std::nullopt;
        if (!lo || !hi || *lo > *hi) {
          problem(where, std::string("\"") + kRange[k] +
                             "\" must be [low, high], ratings 1..10 with low <= high");
          ok = false;
        } else {
          ranges[k] = {static_cast<int>(*lo), static_cast<int>(*hi)};
        }
      }
      const json p = ok ? rule.value("priority", json()) : json();
      if (ok && !(p == "H" || p == "M" || p == "L")) {
        problem(where, "\"priority\" must be \"H\", \"M\" or \"L\"");
        ok = false;
      }
      if (!ok) continue;
      const char c = p.get<std::string>()[0];
      for (int a = ranges[0].first; a <= ranges[0].second; ++a) {
        for (int b = ranges[1].first; b <= ranges[1].second; ++b) {
          for (int d = ranges[2].first; d <= ranges[2].second; ++d) {
            if (ap[a - 1][b - 1][d - 1] == 0) ap[a - 1][b - 1][d - 1] = c;
          }
        }
      }
    }
    for (int a = 0; a < 10; ++a) {
      for (int b = 0; b < 10; ++b) {
        for (int d = 0; d < 10; ++d) {
          if (ap[a][b][d] == 0) {
            problem("action_priority", "no rule covers S " + std::to_string(a + 1) + ", O " +
                                           std::to_string(b + 1) + ", D " +
                                           std::to_string(d + 1) +
                                           " (end with a rule over [1, 10] for all three)");
            s->action_priority = ap;
            return;
          }
        }
      }
    }
    s->action_priority = ap;
  }

  std::string source_;
  std::vector<std::string> problems_;
};

// ---- Worksheet columns -----------------------------------------------------------------------

enum Column {
  kItem, kCause, kCauseId, kMode, kModeId, kEffect, kEffectId, kSeverity, kSeverityValue,
  kOccurrence, kPMode, kDetection, kRpn, kActionPriority, kPEffect,
  kNumInputColumns  // columns below are written by the calibrated worksheet, ignored on import
};

// Canonical header of each input column, in the order export writes them.
constexpr const char* kHeaders[kNumInputColumns] = {
    "item",     "cause",          "cause_id",   "failure_mode",       "mode_id",
    "effect",   "effect_id",      "severity",   "severity_value",     "occurrence",
    "p_mode_given_cause", "detection", "rpn", "action_priority", "p_effect_given_mode"};

// Columns only the calibrated worksheet writes; recognized and ignored on import, so that a
// calibrated worksheet reads back as the prior.
const std::vector<std::string>& calibrated_headers() {
  static const std::vector<std::string> h = {
      "p_mode_calibrated",   "p_mode_lower",         "p_mode_upper",
      "occurrence_calibrated", "rpn_calibrated",     "action_priority_calibrated",
      "moved_mode",          "p_effect_calibrated",  "p_effect_lower",
      "p_effect_upper",      "moved_effect",         "interval_level"};
  return h;
}

std::string normalize_header(std::string h) {
  std::string out;
  std::size_t a = h.find_first_not_of(" \t"), b = h.find_last_not_of(" \t");
  if (a == std::string::npos) return "";
  for (char c : h.substr(a, b - a + 1)) {
    if (c == ' ' || c == '-') c = '_';
    out += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  }
  return out;
}

// Other names of the input columns (normalized as normalize_header does), in the order the
// "known columns" list gives them.
const std::vector<std::pair<std::string, int>>& header_aliases() {
  static const std::vector<std::pair<std::string, int>> a = {
      {"item_function", kItem}, {"item/function", kItem}, {"function", kItem},
      {"mode", kMode}, {"s", kSeverity}, {"o", kOccurrence}, {"d", kDetection},
      {"ap", kActionPriority}};
  return a;
}

std::optional<int> column_of(const std::string& header) {
  for (int c = 0; c < kNumInputColumns; ++c) {
    if (header == kHeaders[c]) return c;
  }
  for (const auto& [alias, c] : header_aliases()) {
    if (header == alias) return c;
  }
  return std::nullopt;
}

// "item (or item_function, item/function, function), cause, ..., severity (or S), ...": every
// input column with its other names, short ones in capitals as worksheets write them.
std::string known_columns() {
  std::string known;
  for (int c = 0; c < kNumInputColumns; ++c) {
    std::string others;
    for (const auto& [alias, column] : header_aliases()) {
      if (column != c) continue;
      std::string shown = alias;
      if (shown.size() <= 2) {
        for (char& ch : shown) ch = static_cast<char>(std::toupper(static_cast<unsigned char>(ch)));
      }
      others += (others.empty() ? "" : ", ") + shown;
    }
    known += std::string(known.empty() ? "" : ", ") + kHeaders[c] +
             (others.empty() ? "" : " (or " + others + ")");
  }
  return known;
}

// The input column a mistyped header most likely meant ("sev" -> "severity"), by
// semantics::closest_name over the canonical names and the aliases of more than two letters.
std::optional<std::string> suggested_column(const std::string& header) {
  std::vector<std::string> names(std::begin(kHeaders), std::end(kHeaders));
  for (const auto& [alias, column] : header_aliases()) {
    if (alias.size() > 2) names.push_back(alias);
  }
  return closest_name(header, names);
}

// [a-z][a-z0-9_]* from free text: lower case, other characters become '_' (runs merged).
std::string slug(const std::string& name) {
  std::string out;
  for (unsigned char c : name) {
    if (std::isalnum(c) && c < 128) {
      out += static_cast<char>(std::tolower(c));
    } else if (!out.empty() && out.back() != '_') {
      out += '_';
    }
  }
  while (!out.empty() && out.back() == '_') out.pop_back();
  if (!out.empty() && !std::isalpha(static_cast<unsigned char>(out[0]))) out = "n_" + out;
  return out;
}

std::optional<int> parse_rating(const std::string& text) {
  int v = 0;
  const auto r = std::from_chars(text.data(), text.data() + text.size(), v);
  if (r.ec != std::errc() || r.ptr != text.data() + text.size() || v < 1 || v > 10) {
    return std::nullopt;
  }
  return v;
}

struct Cell {
  std::size_t row = 0, line = 0;
};

// What the rows say about one node, link or effect, kept with the row that first said it.
struct NodeInfo {
  std::string label;
  Cell first;
};
struct CauseModeInfo {
  std::string cause, mode;
  std::optional<int> o;
  std::optional<double> p;
  int d = 0;
  Cell first;
};
struct ModeEffectInfo {
  std::string mode, effect;
  std::optional<double> p;
  Cell first;
};
struct EffectInfo {
  std::optional<int> s;
  std::optional<double> value;
  Cell first;
};

class WorksheetReader {
 public:
  WorksheetReader(std::string source, const RatingScales& scales)
      : source_(std::move(source)), scales_(scales) {}

  FmeaGraph read(const std::vector<CsvRecord>& records, const std::string& default_name,
                 std::vector<std::string>* notes) {
    if (records.empty()) throw GraphError({source_ + ": empty worksheet (no header row)"});
    header(records[0]);
    if (!problems_.empty()) throw GraphError(problems_);
    for (std::size_t i = 1; i < records.size(); ++i) row(records[i], i + 1);
    if (rows_ == 0 && row_problems_.empty()) problems_.push_back(source_ + ": no worksheet rows");
    throw_if_problems();
    return build(default_name, notes);
  }

 private:
  std::string at(const Cell& c, int column) const {
    std::string where = source_ + ": row " + std::to_string(c.row) + " (line " +
                        std::to_string(c.line) + ")";
    if (column >= 0) {
      where += ", column " + std::to_string(position_[column] + 1) + " (" + kHeaders[column] + ")";
    }
    return where;
  }
  // A problem of a row's cell (column >= 0) or of the row (-1). The same problem on several rows
  // (a column missing from every row, a rating scale's word typed alike throughout) is reported
  // once, with the rows it is on and their count, where the first of them is.
  void problem(const Cell& c, int column, const std::string& what) {
    for (RowProblem& p : row_problems_) {
      if (p.column == column && p.what == what) {
        p.cells.push_back(c);
        return;
      }
    }
    row_problems_.push_back({column, what, {c}});
  }

  // "2-15" or "2, 4, 7-9" (ascending numbers; at most 8 ranges, then "...").
  static std::string ranges(const std::vector<std::size_t>& numbers) {
    std::string out;
    int shown = 0;
    for (std::size_t i = 0; i < numbers.size();) {
      std::size_t j = i;
      while (j + 1 < numbers.size() && numbers[j + 1] == numbers[j] + 1) ++j;
      if (shown++ == 8) return out + ", ...";
      out += (out.empty() ? "" : ", ") + std::to_string(numbers[i]) +
             (j > i ? "-" + std::to_string(numbers[j]) : "");
      i = j + 1;
    }
    return out;
  }

  void throw_if_problems() const {
    if (problems_.empty() && row_problems_.empty()) return;
    std::vector<std::string> all = problems_;
    for (const RowProblem& p : row_problems_) {
      if (p.cells.size() == 1) {
        all.push_back(at(p.cells.front(), p.column) + ": " + p.what);
        continue;
      }
      std::vector<std::size_t> rows, lines;
      for (const Cell& c : p.cells) {
        rows.push_back(c.row);
        lines.push_back(c.line);
      }
      std::string where = source_ + ": rows " + ranges(rows) + " (" +
                          std::to_string(p.cells.size()) + " rows; lines " + ranges(lines) + ")";
      if (p.column >= 0) {
        where += ", column " + std::to_string(position_[p.column] + 1) + " (" +
                 kHeaders[p.column] + ")";
      }
      all.push_back(where + ": " + p.what);
    }
    throw GraphError(all);
  }

  void header(const CsvRecord& h) {
    position_.fill(-1);
    for (std::size_t i = 0; i < h.fields.size(); ++i) {
      const std::string name = normalize_header(h.fields[i]);
      const std::string where = source_ + ": row 1 (line " + std::to_string(h.line) +
                                "), column " + std::to_string(i + 1);
      if (name.empty()) {
        problems_.push_back(where + ": empty header");
        continue;
      }
      const auto& ignored = calibrated_headers();
      if (std::find(ignored.begin(), ignored.end(), name) != ignored.end()) continue;
      const auto c = column_of(name);
      if (!c) {
        const auto guess = suggested_column(name);
        problems_.push_back(where + ": unknown column \"" + h.fields[i] + "\"" +
                            (guess ? " (did you mean \"" + *guess + "\"?)" : "") +
                            "; known: " + known_columns());
        continue;
      }
      if (position_[*c] >= 0) {
        problems_.push_back(where + ": column " + kHeaders[*c] + " given twice (also column " +
                            std::to_string(position_[*c] + 1) + ")");
        continue;
      }
      position_[*c] = static_cast<int>(i);
    }
    auto need = [&](std::initializer_list<int> any, const char* what) {
      for (int c : any) {
        if (position_[c] >= 0) return;
      }
      problems_.push_back(source_ + ": row 1 (line " + std::to_string(h.line) +
                          "): no column for " + what);
    };
    need({kEffect, kEffectId}, "the effect (effect or effect_id)");
    need({kMode, kModeId}, "the failure mode (failure_mode or mode_id)");
    need({kCause, kCauseId}, "the cause (cause or cause_id)");
    need({kSeverity, kSeverityValue}, "the severity (severity or severity_value)");
    need({kOccurrence, kPMode}, "the occurrence (occurrence or p_mode_given_cause)");
    width_ = h.fields.size();
  }

  std::string field(const CsvRecord& r, int column) const {
    if (position_[column] < 0 || static_cast<std::size_t>(position_[column]) >= r.fields.size()) {
      return "";
    }
    return r.fields[position_[column]];
  }

  std::optional<double> probability(const CsvRecord& r, int column, const Cell& c) {
    const std::string t = field(r, column);
    if (t.empty()) return std::nullopt;
    const auto v = parse_finite_double(t);
    if (!v || *v < 0.0 || *v > 1.0) {
      problem(c, column, "\"" + t + "\" is not a probability (a number in [0, 1])");
      return std::nullopt;
    }
    return v;
  }
  std::optional<int> rating(const CsvRecord& r, int column, const Cell& c) {
    const std::string t = field(r, column);
    if (t.empty()) return std::nullopt;
    const auto v = parse_rating(t);
    if (!v) problem(c, column, "\"" + t + "\" is not a rating (an integer 1..10)");
    return v;
  }

  // The id of the node a row names (name and/or id column), or "" if it names none; checks the
  // id and that one id keeps one label.
  std::string node(const CsvRecord& r, int name_col, int id_col, NodeKind kind, const Cell& c) {
    const std::string name = field(r, name_col);
    std::string id = field(r, id_col);
    if (name.empty() && id.empty()) return "";
    if (id.empty()) {
      id = slug(name);
      if (id.empty()) {
        problem(c, name_col, "\"" + name + "\" has no letter or digit to make an id from (give " +
                                 kHeaders[id_col] + ")");
        return "";
      }
    } else if (!is_valid_id(id)) {
      problem(c, id_col, "id \"" + id + "\" is not valid: expected [a-z][a-z0-9_]*");
      return "";
    }
    const std::string label = name == id ? "" : name;
    auto [it, added] = kinds_.try_emplace(id, kind);
    if (!added && it->second != kind) {
      problem(c, name_col >= 0 && !name.empty() ? name_col : id_col,
              "id \"" + id + "\" is already a " + std::string(to_string(it->second)) +
                  "; ids are unique over causes, modes and effects (give " + kHeaders[id_col] +
                  ")");
      return "";
    }
    auto& nodes = kind == NodeKind::kCause ? causes_ : kind == NodeKind::kMode ? modes_ : effects_;
    auto& order = kind == NodeKind::kCause ? cause_order_
                  : kind == NodeKind::kMode ? mode_order_
                                            : effect_order_;
    auto [n, fresh] = nodes.try_emplace(id, NodeInfo{label, c});
    if (fresh) {
      order.push_back(id);
    } else if (n->second.label != label) {
      problem(c, name.empty() ? id_col : name_col,
              std::string(to_string(kind)) + " \"" + id + "\" is named \"" +
                  (label.empty() ? id : label) + "\" here and \"" +
                  (n->second.label.empty() ? id : n->second.label) + "\" on row " +
                  std::to_string(n->second.first.row));
    }
    return id;
  }

  void row(const CsvRecord& r, std::size_t row_number) {
    const Cell c{row_number, r.line};
    if (std::all_of(r.fields.begin(), r.fields.end(),
                    [](const std::string& f) { return f.empty(); })) {
      return;  // a blank spreadsheet row (",,,,")
    }
    // Fewer fields than the header too: a row cut short (a lost separator) would otherwise shift
    // nothing visibly and read its missing cells as empty.
    if (r.fields.size() != width_) {
      problem(c, -1, std::to_string(r.fields.size()) + " fields, the header has " +
                         std::to_string(width_));
      return;
    }
    ++rows_;
    const std::string item = field(r, kItem);
    if (!item.empty()) {
      if (!item_) {
        item_ = item;
        item_cell_ = c;
      } else if (*item_ != item) {
        problem(c, kItem, "item \"" + item + "\" differs from \"" + *item_ + "\" on row " +
                              std::to_string(item_cell_.row) +
                              ": one worksheet is one item (one graph)");
      }
    }
    const std::string cause = node(r, kCause, kCauseId, NodeKind::kCause, c);
    const std::string mode = node(r, kMode, kModeId, NodeKind::kMode, c);
    const std::string effect = node(r, kEffect, kEffectId, NodeKind::kEffect, c);
    if (effect.empty()) {
      if (field(r, kEffect).empty() && field(r, kEffectId).empty()) {
        problem(c, position_[kEffect] >= 0 ? kEffect : kEffectId, "missing effect");
      }
      return;
    }
    if (!cause.empty() && mode.empty() && field(r, kMode).empty() && field(r, kModeId).empty()) {
      problem(c, position_[kMode] >= 0 ? kMode : kModeId,
              "missing failure mode (a row with a cause names the mode it leads to)");
      return;
    }
    effect_ratings(r, effect, c);
    if (!mode.empty()) mode_effect(r, mode, effect, c);
    if (!cause.empty() && !mode.empty()) cause_mode(r, cause, mode, c);
  }

  // A rating and the exact value it stands for (S and severity_value, O and
  // p_mode_given_cause): false, with the problem recorded, unless at least one is given and, when
  // both are, the rating is the value's.
  bool rated(const CsvRecord& r, const Cell& c, int rating_col, int value_col, const char* name,
             const char* letter, int (RatingScales::*rating_of)(double) const,
             std::optional<int>* out_rating, std::optional<double>* out_value) {
    *out_rating = rating(r, rating_col, c);
    *out_value = probability(r, value_col, c);
    if (!*out_rating && !*out_value) {
      if (field(r, rating_col).empty() && field(r, value_col).empty()) {
        problem(c, position_[rating_col] >= 0 ? rating_col : value_col,
                std::string("missing ") + name + " " + letter + " (a rating 1..10)");
      }
      return false;
    }
    if (*out_rating && *out_value) {
      const int expected = (scales_.*rating_of)(**out_value);
      if (expected != **out_rating) {
        problem(c, rating_col, std::string(letter) + " " + std::to_string(**out_rating) +
                                   " does not match " + kHeaders[value_col] + " " +
                                   number_text(**out_value) + " (rating " +
                                   std::to_string(expected) + " on the scale); clear one of them");
        return false;
      }
    }
    return true;
  }

  void effect_ratings(const CsvRecord& r, const std::string& effect, const Cell& c) {
    std::optional<int> s;
    std::optional<double> v;
    if (!rated(r, c, kSeverity, kSeverityValue, "severity", "S", &RatingScales::severity_rating,
               &s, &v)) {
      return;
    }
    auto [it, fresh] = effect_info_.try_emplace(effect, EffectInfo{s, v, c});
    if (fresh) return;
    const EffectInfo& e = it->second;
    const double here = v ? *v : scales_.severity[*s - 1].value;
    const double there = e.value ? *e.value : scales_.severity[*e.s - 1].value;
    if (here != there) {
      problem(c, v ? kSeverityValue : kSeverity,
              "effect \"" + effect + "\" has severity " + number_text(here) + " here and " +
                  number_text(there) + " on row " + std::to_string(e.first.row));
    }
  }

  void mode_effect(const CsvRecord& r, const std::string& mode, const std::string& effect,
                   const Cell& c) {
    const auto p = probability(r, kPEffect, c);
    const std::string key = mode + '\n' + effect;
    auto [it, fresh] = me_.try_emplace(key, ModeEffectInfo{mode, effect, p, c});
    if (fresh) {
      me_order_.push_back(key);
    } else if (it->second.p != p) {
      problem(c, kPEffect, "P(" + effect + " | " + mode + ") is " +
                               (p ? number_text(*p) : "not given") + " here and " +
                               (it->second.p ? number_text(*it->second.p) : "not given") +
                               " on row " + std::to_string(it->second.first.row));
    }
  }

  void cause_mode(const CsvRecord& r, const std::string& cause, const std::string& mode,
                  const Cell& c) {
    std::optional<int> o;
    std::optional<double> p;
    const auto d = rating(r, kDetection, c);
    if (!rated(r, c, kOccurrence, kPMode, "occurrence", "O", &RatingScales::occurrence_rating, &o,
               &p)) {
      return;
    }
    const std::string key = cause + '\n' + mode;
    auto [it, fresh] = cm_.try_emplace(key, CauseModeInfo{cause, mode, o, p, d.value_or(0), c});
    if (fresh) {
      cm_order_.push_back(key);
      return;
    }
    const CauseModeInfo& l = it->second;
    const std::string link = "(" + cause + " -> " + mode + ")";
    const std::string first = " on row " + std::to_string(l.first.row);
    if (l.o != o || l.p != p) {
      problem(c, p ? kPMode : kOccurrence,
              "the occurrence of " + link + " differs from the one" + first +
                  " (every row of one cause -> mode link gives the same O and p)");
    }
    if (l.d != d.value_or(0)) {
      problem(c, kDetection, "the detection of " + link + " differs from the one" + first);
    }
  }

  FmeaGraph build(const std::string& default_name, std::vector<std::string>* notes) {
    FmeaGraph g(item_.value_or(default_name));
    g.set_source(source_);
    for (const auto& id : cause_order_) g.cause(id, causes_.at(id).label);
    for (const auto& id : mode_order_) g.mode(id, modes_.at(id).label);
    for (const auto& id : effect_order_) {
      const EffectInfo& e = effect_info_.at(id);
      g.effect(id, e.value ? *e.value : scales_.severity[*e.s - 1].value, effects_.at(id).label);
    }
    // P(mode | cause): the exact p where given, else the cause's O weights normalized.
    std::map<std::string, std::vector<const CauseModeInfo*>> by_cause;
    for (const auto& key : cm_order_) by_cause[cm_.at(key).cause].push_back(&cm_.at(key));
    for (const auto& cause : cause_order_) {
      auto it = by_cause.find(cause);
      if (it == by_cause.end()) continue;  // reported by validate(): no outgoing link
      const auto& links = it->second;
      const bool exact = links.front()->p.has_value();
      double sum = 0.0;
      for (const CauseModeInfo* l : links) {
        if (l->p.has_value() != exact) {
          problem(l->first, kPMode,
                  "cause \"" + cause + "\": give p_mode_given_cause on every row of the cause " +
                      "or on none (row " + std::to_string(links.front()->first.row) +
                      (exact ? " gives it)" : " does not)"));
        }
        sum += exact ? l->p.value_or(0.0) : scales_.occurrence[l->o.value_or(1) - 1].value;
      }
      if (!exact && !(sum > 0.0)) {
        std::string rows;
        for (const CauseModeInfo* l : links) {
          rows += (rows.empty() ? "" : ", ") + std::to_string(l->first.row);
        }
        problem(links.front()->first, kOccurrence,
                "cause \"" + cause + "\": its occurrences cannot be normalized, every rating " +
                    "maps to probability 0 on the scale (rows " + rows + ")");
        continue;
      }
      if (exact && std::abs(sum - 1.0) > 1e-6) {
        problem(links.front()->first, kPMode,
                "cause \"" + cause + "\": p_mode_given_cause sums to " + number_text(sum) +
                    " over its modes, expected 1");
      }
      for (const CauseModeInfo* l : links) {
        const double p = exact ? l->p.value_or(0.0)
                               : scales_.occurrence[l->o.value_or(1) - 1].value / sum;
        g.link(l->cause, l->mode, p);
        if (l->d > 0) g.set_detection(*g.find(l->cause), *g.find(l->mode), l->d);
      }
    }
    // P(effect | mode): exact where given, else split evenly.
    std::map<std::string, std::vector<const ModeEffectInfo*>> by_mode;
    for (const auto& key : me_order_) by_mode[me_.at(key).mode].push_back(&me_.at(key));
    std::vector<std::string> even;
    for (const auto& mode : mode_order_) {
      auto it = by_mode.find(mode);
      if (it == by_mode.end()) continue;
      const auto& links = it->second;
      const bool exact = links.front()->p.has_value();
      for (const ModeEffectInfo* l : links) {
        if (l->p.has_value() != exact) {
          problem(l->first, kPEffect,
                  "mode \"" + mode + "\": give p_effect_given_mode on every row of the mode or " +
                      "on none (row " + std::to_string(links.front()->first.row) +
                      (exact ? " gives it)" : " does not)"));
        }
        g.link(l->mode, l->effect,
               exact ? l->p.value_or(0.0) : 1.0 / static_cast<double>(links.size()));
      }
      if (!exact && links.size() > 1) even.push_back(mode);
    }
    throw_if_problems();
    g.validate();
    if (notes && !even.empty()) {
      std::string list;
      for (const auto& m : even) list += (list.empty() ? "" : ", ") + m;
      notes->push_back("P(effect | mode) not given (p_effect_given_mode) for " +
                       std::to_string(even.size()) + " mode(s) with several effects, split " +
                       "evenly over their effects: " + list);
    }
    return g;
  }

  std::string source_;
  const RatingScales& scales_;
  std::array<int, kNumInputColumns> position_{};
  std::size_t width_ = 0;
  std::size_t rows_ = 0;
  std::vector<std::string> problems_;  // of the header and the whole sheet
  struct RowProblem {
    int column;
    std::string what;
    std::vector<Cell> cells;  // every row it is on, in order
  };
  std::vector<RowProblem> row_problems_;
  std::optional<std::string> item_;
  Cell item_cell_;
  std::unordered_map<std::string, NodeKind> kinds_;
  std::unordered_map<std::string, NodeInfo> causes_, modes_, effects_;
  std::vector<std::string> cause_order_, mode_order_, effect_order_;
  std::unordered_map<std::string, CauseModeInfo> cm_;
  std::vector<std::string> cm_order_;
  std::unordered_map<std::string, ModeEffectInfo> me_;
  std::vector<std::string> me_order_;
  std::unordered_map<std::string, EffectInfo> effect_info_;
};

std::string name_or_id(const NodeProperties& n) { return n.label.empty() ? n.id : n.label; }

std::vector<std::string> row_fields(const FmeaGraph& g, const WorksheetRow* r, Vertex cause,
                                    bool has_cause, Vertex mode, bool has_mode, Vertex effect) {
  std::vector<std::string> f(kNumInputColumns);
  f[kItem] = g.name();
  if (has_cause) {
    f[kCause] = name_or_id(g.node(cause));
    f[kCauseId] = g.node(cause).id;
  }
  if (has_mode) {
    f[kMode] = name_or_id(g.node(mode));
    f[kModeId] = g.node(mode).id;
  }
  f[kEffect] = name_or_id(g.node(effect));
  f[kEffectId] = g.node(effect).id;
  f[kSeverityValue] = number_text(g.node(effect).severity);
  if (r) {
    f[kSeverity] = std::to_string(r->s);
    f[kOccurrence] = std::to_string(r->o);
    f[kPMode] = number_text(r->p_mode);
    if (r->d > 0) {
      f[kDetection] = std::to_string(r->d);
      f[kRpn] = std::to_string(r->rpn);
      f[kActionPriority] = std::string(1, r->action_priority);
    }
    f[kPEffect] = number_text(r->p_effect);
  }
  return f;
}

}  // namespace

// ---- RatingScales ----------------------------------------------------------------------------

int RatingScales::severity_rating(double s) const { return nearest_level(severity, s, false); }
int RatingScales::occurrence_rating(double p) const { return nearest_level(occurrence, p, true); }
char RatingScales::priority(int s, int o, int d) const {
  if (s < 1 || s > 10 || o < 1 || o > 10 || d < 1 || d > 10) {
    throw std::invalid_argument("action priority of S " + std::to_string(s) + ", O " +
                                std::to_string(o) + ", D " + std::to_string(d) +
                                ": ratings are 1..10");
  }
  return action_priority[s - 1][o - 1][d - 1];
}

RatingScales parse_rating_scales(const std::string& text, const std::string& source) {
  json doc;
  try {
    doc = parse_json_strict(text, source);
  } catch (const JsonInputError& e) {
    throw GraphError({e.what()});
  }
  return ScalesReader(source).read(doc);
}

RatingScales load_rating_scales(const std::string& path) {
  std::string text;
  try {
    text = read_input_file(path, kMaxGraphFileBytes);
  } catch (const JsonInputError& e) {
    throw GraphError({e.what()});
  }
  return parse_rating_scales(text, path);
}

const RatingScales& default_rating_scales() {
  static const RatingScales scales =
      parse_rating_scales(internal::default_scales_json(), "default rating scales");
  return scales;
}

// ---- Worksheets ------------------------------------------------------------------------------

std::vector<WorksheetRow> worksheet_rows(const FmeaGraph& graph, const RatingScales& scales) {
  std::vector<WorksheetRow> rows;
  const BoostGraph& bg = graph.boost_graph();
  auto sorted_targets = [&](Vertex v) {
    std::vector<std::pair<Vertex, LinkProperties>> out;
    for (auto e : boost::make_iterator_range(boost::out_edges(v, bg))) {
      out.emplace_back(boost::target(e, bg), bg[e]);
    }
    std::sort(out.begin(), out.end(),
              [](const auto& a, const auto& b) { return a.first < b.first; });
    return out;
  };
  for (Vertex c : graph.causes()) {
    for (const auto& [m, cm] : sorted_targets(c)) {
      for (const auto& [e, me] : sorted_targets(m)) {
        WorksheetRow r;
        r.cause = c;
        r.mode = m;
        r.effect = e;
        r.p_mode = cm.p;
        r.p_effect = me.p;
        r.severity = graph.node(e).severity;
        r.s = scales.severity_rating(r.severity);
        r.o = scales.occurrence_rating(r.p_mode);
        r.d = cm.detection;
        if (r.d > 0) {
          r.rpn = r.s * r.o * r.d;
          r.action_priority = scales.priority(r.s, r.o, r.d);
        }
        rows.push_back(r);
      }
    }
  }
  return rows;
}

std::vector<WorksheetRow> rank_worksheet(std::vector<WorksheetRow> rows) {
  std::stable_sort(rows.begin(), rows.end(), [](const WorksheetRow& a, const WorksheetRow& b) {
    if ((a.d > 0) != (b.d > 0)) return a.d > 0;
    if (a.d > 0 && a.rpn != b.rpn) return a.rpn > b.rpn;
    if (a.s * a.o != b.s * b.o) return a.s * a.o > b.s * b.o;
    return a.s > b.s;
  });
  return rows;
}

std::string worksheet_csv(const FmeaGraph& graph, const RatingScales& scales) {
  std::string out = csv_record(std::vector<std::string>(kHeaders, kHeaders + kNumInputColumns));
  std::vector<bool> mode_has_cause(boost::num_vertices(graph.boost_graph()), false);
  std::vector<bool> effect_has_mode(boost::num_vertices(graph.boost_graph()), false);
  for (const WorksheetRow& r : worksheet_rows(graph, scales)) {
    out += csv_record(row_fields(graph, &r, r.cause, true, r.mode, true, r.effect));
    mode_has_cause[r.mode] = true;
  }
  const BoostGraph& bg = graph.boost_graph();
  for (Vertex m : graph.modes()) {
    std::vector<std::pair<Vertex, double>> targets;
    for (auto e : boost::make_iterator_range(boost::out_edges(m, bg))) {
      targets.emplace_back(boost::target(e, bg), bg[e].p);
      effect_has_mode[boost::target(e, bg)] = true;
    }
    if (mode_has_cause[m]) continue;
    std::sort(targets.begin(), targets.end());
    for (const auto& [e, p] : targets) {
      auto f = row_fields(graph, nullptr, 0, false, m, true, e);
      f[kSeverity] = std::to_string(scales.severity_rating(graph.node(e).severity));
      f[kPEffect] = number_text(p);
      out += csv_record(f);
    }
  }
  for (Vertex e : graph.effects()) {
    if (effect_has_mode[e]) continue;
    auto f = row_fields(graph, nullptr, 0, false, 0, false, e);
    f[kSeverity] = std::to_string(scales.severity_rating(graph.node(e).severity));
    out += csv_record(f);
  }
  return out;
}

FmeaGraph parse_worksheet(const std::string& text, const std::string& source,
                          const RatingScales& scales, const std::string& name_if_no_item,
                          std::vector<std::string>* notes) {
  std::vector<CsvRecord> records;
  try {
    records = parse_csv(text, source);
  } catch (const CsvError& e) {
    throw GraphError({e.what()});
  }
  return WorksheetReader(source, scales).read(records, name_if_no_item, notes);
}

FmeaGraph load_worksheet(const std::string& path, const RatingScales& scales,
                         std::vector<std::string>* notes) {
  std::string text;
  try {
    text = read_input_file(path, kMaxWorksheetBytes);
  } catch (const JsonInputError& e) {
    throw GraphError({e.what()});
  }
  return parse_worksheet(text, path, scales, std::filesystem::path(path).stem().string(), notes);
}

void copy_detection(const FmeaGraph& from, FmeaGraph* to) {
  const BoostGraph& bg = from.boost_graph();
  for (Vertex c : from.causes()) {
    for (auto e : boost::make_iterator_range(boost::out_edges(c, bg))) {
      if (bg[e].detection == 0) continue;
      const auto f = to->find(from.node(c).id);
      const auto t = to->find(from.node(boost::target(e, bg)).id);
      if (f && t && to->link_p(*f, *t)) to->set_detection(*f, *t, bg[e].detection);
    }
  }
}

std::string calibrated_worksheet_csv(const FmeaGraph& prior, const Tables& calibrated,
                                     const CalibratedIntervals* intervals,
                                     const RatingScales& scales) {
  const Tables prior_tables = tables_from_graph(prior);
  if (!prior_tables.schema.same_nodes(calibrated.schema)) {
    throw std::invalid_argument("calibrated worksheet: the calibrated tables' nodes differ from "
                                "the prior's");
  }
  std::vector<std::string> header(kHeaders, kHeaders + kNumInputColumns);
  for (const auto& h : calibrated_headers()) header.push_back(h);
  std::string out = csv_record(header);
  // Table indices of graph vertices.
  std::unordered_map<Vertex, int> index;
  for (std::size_t i = 0; i < prior.causes().size(); ++i) index[prior.causes()[i]] = int(i);
  for (std::size_t i = 0; i < prior.modes().size(); ++i) index[prior.modes()[i]] = int(i);
  for (std::size_t i = 0; i < prior.effects().size(); ++i) index[prior.effects()[i]] = int(i);
  auto outside = [](double prior_p, double lo, double hi) {
    if (std::isnan(lo) || std::isnan(hi)) return std::string();
    return std::string(prior_p < lo || prior_p > hi ? "yes" : "no");
  };
  for (const WorksheetRow& r : worksheet_rows(prior, scales)) {
    auto f = row_fields(prior, &r, r.cause, true, r.mode, true, r.effect);
    const int c = index.at(r.cause), m = index.at(r.mode), e = index.at(r.effect);
    const double p_mode = calibrated.w_cm(c, m);
    const double p_effect = calibrated.w_me(m, e);
    const int o = scales.occurrence_rating(p_mode);
    f.push_back(number_text(p_mode));
    if (intervals) {
      f.push_back(number_text(intervals->cm_lower(c, m)));
      f.push_back(number_text(intervals->cm_upper(c, m)));
    } else {
      f.insert(f.end(), 2, "");
    }
    f.push_back(std::to_string(o));
    if (r.d > 0) {
      f.push_back(std::to_string(r.s * o * r.d));
      f.push_back(std::string(1, scales.priority(r.s, o, r.d)));
    } else {
      f.insert(f.end(), 2, "");
    }
    f.push_back(intervals ? outside(r.p_mode, intervals->cm_lower(c, m), intervals->cm_upper(c, m))
                          : "");
    f.push_back(number_text(p_effect));
    if (intervals) {
      f.push_back(number_text(intervals->me_lower(m, e)));
      f.push_back(number_text(intervals->me_upper(m, e)));
      f.push_back(
          outside(r.p_effect, intervals->me_lower(m, e), intervals->me_upper(m, e)));
      f.push_back(number_text(intervals->level));
    } else {
      f.insert(f.end(), 4, "");
    }
    out += csv_record(f);
  }
  return out;
}

}  // namespace fmea::semantics
