#include "fmea/semantics/csv.hpp"

#include <csv.h>

#include <memory>

namespace fmea::semantics {
namespace {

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
  b->current.fields.emplace_back(static_cast<const char*>(data), size);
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
  return std::move(b.records);
}

std::string csv_field(std::string_view value) {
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
