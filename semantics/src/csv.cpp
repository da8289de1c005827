#include "fmea/semantics/csv.hpp"

#include <csv.h>

#include "fmea/semantics/printable.hpp"

#include <cctype>
#include <cstdio>
#include <memory>

namespace fmea::semantics {
namespace {

// OWASP's CSV-injection triggers: a spreadsheet reads a cell that starts with one of these as a
// formula (or, for tab and CR, may strip them and read what follows as one).
bool formula_trigger(char c) {
  return c == '=' || c == '+' || c == '-' || c == '@' || c == '\t' || c == '\r';
}

// A whole decimal number ("-0.25", "+3", "1e-5"): no formula, so it is written as it is.
bool decimal_number(std::string_view s) {
  std::size_t i = 0;
  const auto digits = [&] {
    const std::size_t start = i;
    while (i < s.size() && std::isdigit(static_cast<unsigned char>(s[i]))) ++i;
    return i - start;
  };
  if (i < s.size() && (s[i] == '+' || s[i] == '-')) ++i;
  std::size_t mantissa = digits();
  if (i < s.size() && s[i] == '.') {
    ++i;
    mantissa += digits();
  }
  if (mantissa == 0) return false;
  if (i < s.size() && (s[i] == 'e' || s[i] == 'E')) {
    ++i;
    if (i < s.size() && (s[i] == '+' || s[i] == '-')) ++i;
    if (digits() == 0) return false;
  }
  return i == s.size();
}

// What libcsv's callbacks build: the records so far and the one being read.
struct CsvBuilder {
  std::vector<CsvRecord> records;
  CsvRecord current;
  std::size_t line = 1;  // line being fed
  bool in_record = false;
};

void on_field(void* data, std::size_t size, void* builder_ptr) {
  auto* b = static_cast<CsvBuilder*>(builder_ptr);
  if (!b->in_record) {
    b->current.line = b->line;
    b->in_record = true;
  }
  std::string_view field(static_cast<const char*>(data), size);
  // The inverse of csv_field's inert prefix: "'=x" is the text "=x", "''x" the text "'x".
  if (field.size() >= 2 && field[0] == kInertPrefix &&
      (formula_trigger(field[1]) || field[1] == kInertPrefix)) {
    field.remove_prefix(1);
  }
  b->current.fields.emplace_back(field);
}

void on_record(int, void* builder_ptr) {
  auto* b = static_cast<CsvBuilder*>(builder_ptr);
  if (!b->in_record) b->current.line = b->line;
  b->records.push_back(std::move(b->current));
  b->current = CsvRecord{};
  b->in_record = false;
}

}  // namespace

std::vector<CsvRecord> parse_csv(std::string_view text, const std::string& source) {
  if (text.substr(0, 3) == "\xEF\xBB\xBF") text.remove_prefix(3);
  if (const auto nul = text.find('\0'); nul != std::string_view::npos) {
    std::size_t line = 1;
    for (std::size_t i = 0; i < nul; ++i) line += text[i] == '\n';
    throw CsvError(source + ":" + std::to_string(line) + ": NUL byte (CSV text cannot hold one)");
  }
  csv_parser parser;
  if (csv_init(&parser, CSV_STRICT | CSV_STRICT_FINI) != 0) {
    throw CsvError(source + ": cannot start the CSV parser");
  }
  std::unique_ptr<csv_parser, void (*)(csv_parser*)> guard(&parser, csv_free);
  CsvBuilder b;
  // Fed one line at a time so that every record knows the line it starts on.
  std::size_t start = 0;
  while (start < text.size()) {
    std::size_t end = text.find('\n', start);
    end = end == std::string_view::npos ? text.size() : end + 1;
    const std::size_t n = end - start;
    if (csv_parse(&parser, text.data() + start, n, on_field, on_record, &b) != n) {
      throw CsvError(source + ":" + std::to_string(b.line) + ": malformed CSV: " +
                     csv_strerror(csv_error(&parser)) +
                     " (a quote inside an unquoted field, or text after a closing quote)");
    }
    ++b.line;
    start = end;
  }
  if (csv_fini(&parser, on_field, on_record, &b) != 0) {
    throw CsvError(source + ":" + std::to_string(b.current.line) +
                   ": malformed CSV: a quoted field is never closed");
  }
  // Text in another encoding (a Latin-1 or Windows-1252 export) would reach the graph and fail
  // later without a row or column: refuse it here, naming both.
  for (const CsvRecord& r : b.records) {
    for (std::size_t k = 0; k < r.fields.size(); ++k) {
      const auto bad = first_invalid_utf8(r.fields[k]);
      if (!bad) continue;
      std::string column = "field " + std::to_string(k + 1);
      if (&r != &b.records.front() && k < b.records.front().fields.size()) {
        column += " (column '" + printable(b.records.front().fields[k]) + "')";
      }
      char byte[8];
      std::snprintf(byte, sizeof byte, "0x%02X", static_cast<unsigned char>(r.fields[k][*bad]));
      throw CsvError(source + ":" + std::to_string(r.line) + ": " + column + ": byte " + byte +
                     " at position " + std::to_string(*bad + 1) +
                     " is not UTF-8; expected UTF-8 text (from a Latin-1 or Windows-1252 export, "
                     "convert it first: iconv -f latin1 -t utf-8 IN.csv > OUT.csv, or save as "
                     "\"CSV UTF-8\")");
    }
  }
  return std::move(b.records);
}

std::string csv_field(std::string_view value) {
  std::string inert;
  if (!value.empty() && (formula_trigger(value.front()) || value.front() == kInertPrefix) &&
      !decimal_number(value)) {
    inert = kInertPrefix;
    inert += value;
    value = inert;
  }
  const bool quote = value.find_first_of(",\"\r\n") != std::string_view::npos ||
                     (!value.empty() && (value.front() == ' ' || value.front() == '\t' ||
                                         value.back() == ' ' || value.back() == '\t'));
  if (!quote) return std::string(value);
  std::string out = "\"";
  for (char c : value) {
    if (c == '"') out += '"';
    out += c;
  }
  return out + "\"";
}

std::string csv_record(const std::vector<std::string>& fields) {
  std::string out;
  for (std::size_t i = 0; i < fields.size(); ++i) {
    if (i > 0) out += ',';
    out += csv_field(fields[i]);
  }
  return out + "\r\n";
}

}  // namespace fmea::semantics
