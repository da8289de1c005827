// RFC 4180 CSV, read through libcsv (Debian's libcsv-dev) in strict mode: quoted fields with
// embedded commas, quotes ("") and line breaks, CRLF or LF line ends, a UTF-8 byte order mark at
// the start (skipped). Blank lines are skipped; unquoted fields lose surrounding spaces and tabs
// (libcsv's default), quoted fields are kept as written.
//
// Formula injection (OWASP, "CSV Injection"): a spreadsheet runs a cell that starts with `=`,
// `+`, `-`, `@`, a tab or a CR as a formula. csv_field writes such a text with a leading
// apostrophe, which spreadsheets show as text ("=HYPERLINK(...)" is written "'=HYPERLINK(...)");
// a whole decimal number ("-0.25") is no formula and is written as it is. A text that starts with
// an apostrophe gets one more, so that parse_csv can undo exactly what csv_field did: a field
// that starts with an apostrophe followed by a trigger or another apostrophe loses that first
// apostrophe. Every CSV the project writes goes through csv_field.
#pragma once

#include <cstddef>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace fmea::semantics {

// A refused CSV text: what() is "source:line: problem".
class CsvError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct CsvRecord {
  std::size_t line = 0;  // line (1-based) on which the record starts
  std::vector<std::string> fields;
};

// The apostrophe that makes a formula-like cell inert (see the top of this file).
inline constexpr char kInertPrefix = '\'';

// Every record of `text`, in order; fields that csv_field made inert are read back as the text
// they were written from. Throws CsvError naming `source` and the line for malformed
// quoting (a quote inside an unquoted field, text after a closing quote, a quote left open at the
// end) and for NUL bytes.
std::vector<CsvRecord> parse_csv(std::string_view text, const std::string& source);

// One field as RFC 4180 writes it: quoted (with quotes doubled) when it holds a comma, a quote,
// a line break or leading/trailing blanks, as is otherwise; a text a spreadsheet would run as a
// formula (or one that starts with an apostrophe) made inert by a leading apostrophe.
std::string csv_field(std::string_view value);
// A record: the fields joined by commas, ended by CRLF.
std::string csv_record(const std::vector<std::string>& fields);

}  // namespace fmea::semantics
