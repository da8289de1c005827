#include "fmea/semantics/csv.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <random>
#include <string>
#include <vector>

namespace fmea::semantics {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;

std::vector<std::vector<std::string>> fields_of(const std::vector<CsvRecord>& records) {
  std::vector<std::vector<std::string>> out;
  for (const auto& r : records) out.push_back(r.fields);
  return out;
}

TEST(Csv, QuotedFieldsKeepCommasQuotesAndLineBreaks) {
  const auto records = parse_csv(
      "a,b,c\n\"x, y\",\"say \"\"hi\"\"\",\"two\nlines\"\nplain,,end\n", "t.csv");
  ASSERT_EQ(records.size(), 3u);
  EXPECT_THAT(records[1].fields, ElementsAre("x, y", "say \"hi\"", "two\nlines"));
  EXPECT_THAT(records[2].fields, ElementsAre("plain", "", "end"));
  // The third record starts on line 4: the second spans lines 2 and 3.
  EXPECT_EQ(records[0].line, 1u);
  EXPECT_EQ(records[1].line, 2u);
  EXPECT_EQ(records[2].line, 4u);
}

TEST(Csv, CrlfAndAByteOrderMarkAreRead) {
  const auto crlf = parse_csv("\xEF\xBB\xBFid,p\r\nslip,0.5\r\n\"a\r\nb\",1\r\n", "t.csv");
  EXPECT_THAT(fields_of(crlf)[0], ElementsAre("id", "p"));  // no BOM in the first header
  EXPECT_THAT(fields_of(crlf)[1], ElementsAre("slip", "0.5"));
  EXPECT_THAT(fields_of(crlf)[2], ElementsAre("a\r\nb", "1"));
  // The same text with LF and no final line end gives the same records.
  const auto lf = parse_csv("id,p\nslip,0.5\n\"a\r\nb\",1", "t.csv");
  EXPECT_EQ(fields_of(lf), fields_of(crlf));
}

TEST(Csv, BlankLinesAreSkippedButCounted) {
  const auto records = parse_csv("a,b\n\n1,2\r\n\r\n3,4\n", "t.csv");
  ASSERT_EQ(records.size(), 3u);
  EXPECT_EQ(records[1].line, 3u);
  EXPECT_EQ(records[2].line, 5u);
}

TEST(Csv, MalformedQuotingNamesTheLine) {
  try {
    parse_csv("a,b\n1,2\nx\"y,3\n", "bad.csv");
    FAIL() << "a quote inside an unquoted field was accepted";
  } catch (const CsvError& e) {
    EXPECT_THAT(e.what(), HasSubstr("bad.csv:3: malformed CSV"));
  }
  try {
    parse_csv("a,b\n\"closed\"then,2\n", "bad.csv");
    FAIL() << "text after a closing quote was accepted";
  } catch (const CsvError& e) {
    EXPECT_THAT(e.what(), HasSubstr("bad.csv:2: malformed CSV"));
  }
  try {
    parse_csv("a,b\n1,\"never closed\n2,3\n", "bad.csv");
    FAIL() << "an open quote at the end was accepted";
  } catch (const CsvError& e) {
    EXPECT_THAT(e.what(), HasSubstr("bad.csv:2: malformed CSV: a quoted field is never closed"));
  }
}

TEST(Csv, NulByteIsRefusedWithItsLine) {
  const std::string text = std::string("a,b\n1,2\n3,") + '\0' + "\n";
  EXPECT_THROW(
      {
        try {
          parse_csv(text, "nul.csv");
        } catch (const CsvError& e) {
          EXPECT_THAT(e.what(), HasSubstr("nul.csv:3: NUL byte"));
          throw;
        }
      },
      CsvError);
}

TEST(Csv, WrittenRecordsReadBackToTheSameFields) {
  std::mt19937_64 rng(7);
  const std::string alphabet = "ab ,\"\r\n\tz1=+-@'";
  std::uniform_int_distribution<int> len(0, 8), pick(0, static_cast<int>(alphabet.size()) - 1);
  std::vector<std::vector<std::string>> rows;
  std::string text;
  for (int r = 0; r < 200; ++r) {
    std::vector<std::string> row;
    for (int f = 0; f < 4; ++f) {
      std::string s;
      for (int k = len(rng); k > 0; --k) s += alphabet[pick(rng)];
      row.push_back(s);
    }
    rows.push_back(row);
    text += csv_record(row);
  }
  EXPECT_EQ(fields_of(parse_csv(text, "w.csv")), rows);
  EXPECT_EQ(csv_field("plain"), "plain");
  EXPECT_EQ(csv_field("a,b"), "\"a,b\"");
  EXPECT_EQ(csv_field(" lead"), "\" lead\"");
}

// OWASP's CSV-injection advice: no written cell starts with =, +, -, @, tab or CR unless it is a
// whole number; the apostrophe that makes it inert is gone when the file is read back.
TEST(Csv, CellsASpreadsheetWouldRunAreWrittenInertAndReadBackAsThemselves) {
  const std::vector<std::string> formulas = {
      "=HYPERLINK(\"http://x\",\"y\")", "=cmd|' /C calc'!A0", "+1+2", "-2+3", "@SUM(A1)",
      "\t=1", "\r=1", "'quoted", "'=already inert", "''", "'", "-", "=", "-1e5x"};
  for (const auto& f : formulas) {
    const std::string written = csv_field(f);
    const std::size_t first = written.front() == '"' ? 1 : 0;
    EXPECT_EQ(written[first], '\'') << "'" << f << "' written as " << written;
    EXPECT_EQ(fields_of(parse_csv(csv_record({f, "x"}), "f.csv")),
              (std::vector<std::vector<std::string>>{{f, "x"}}))
        << written;
  }
  // Numbers are no formulas: they stay as written, so that numeric columns stay numbers.
  for (const char* number : {"-0.25", "+3", "-1e-5", "-.5", "12", "-7."}) {
    EXPECT_EQ(csv_field(number), number);
  }
  // A cell an engineer typed with an apostrophe of their own before a plain text keeps it.
  EXPECT_EQ(fields_of(parse_csv("'abc,'1\n", "f.csv")),
            (std::vector<std::vector<std::string>>{{"'abc", "'1"}}));
}

}  // namespace
}  // namespace fmea::semantics
