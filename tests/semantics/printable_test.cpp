#include "fmea/semantics/printable.hpp"

#include "fmea/semantics/csv.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <string>

namespace fmea::semantics {
namespace {

using ::testing::HasSubstr;

TEST(Printable, TerminalControlBytesAreEscapedAndTextIsKept) {
  // ESC [ 2 J clears a terminal, BEL rings, ESC ] 0 ; ... BEL sets its title.
  EXPECT_EQ(printable("id '\x1b[2J\x07x'"), "id '\\x1B[2J\\x07x'");
  EXPECT_EQ(printable("\x1b]0;owned\x07"), "\\x1B]0;owned\\x07");
  EXPECT_EQ(printable(std::string("a\0b", 3)), "a\\x00b");
  EXPECT_EQ(printable("cr\rdel\x7f"), "cr\\x0Ddel\\x7F");
  // Line feeds and tabs stay: messages of several lines (a worksheet's problems) stay readable.
  EXPECT_EQ(printable("row 2: x\n\trow 3: y"), "row 2: x\n\trow 3: y");
  // UTF-8 text is unchanged; C1 controls (CSI is U+009B) and bytes that are not UTF-8 escaped.
  EXPECT_EQ(printable("Düse → Lüfter ✓ 𝔽"), "Düse → Lüfter ✓ 𝔽");
  EXPECT_EQ(printable("\xc2\x9b" "31m"), "\\u009B31m");
  EXPECT_EQ(printable("caf\xe9 \x9b"), "caf\\xE9 \\x9B");
  // Overlong forms, surrogates and beyond U+10FFFF are not UTF-8.
  EXPECT_EQ(printable("\xc0\xaf"), "\\xC0\\xAF");
  EXPECT_EQ(printable("\xed\xa0\x80"), "\\xED\\xA0\\x80");
  EXPECT_EQ(printable("\xf4\x90\x80\x80"), "\\xF4\\x90\\x80\\x80");
  EXPECT_EQ(printable("\xe2\x82"), "\\xE2\\x82");  // cut short
}

TEST(Printable, FirstInvalidUtf8ByteIsFound) {
  EXPECT_FALSE(first_invalid_utf8("plain ✓ text").has_value());
  EXPECT_EQ(first_invalid_utf8("Dus\xe9"), 3u);
  EXPECT_EQ(first_invalid_utf8("\xe2\x82"), 0u);
}

// A Latin-1 worksheet is refused where it is read, naming the line, the column and the encoding
// (it used to fail later with a raw json.exception and no row or column).
TEST(Printable, CsvInAnotherEncodingIsRefusedNamingLineColumnAndEncoding) {
  const std::string latin1 = "Item,Cause,Failure mode\npump,Dus\xe9,leak\n";
  try {
    parse_csv(latin1, "ws.csv");
    FAIL() << "accepted";
  } catch (const CsvError& e) {
    EXPECT_THAT(e.what(), HasSubstr("ws.csv:2: field 2 (column 'Cause'): byte 0xE9 at position 4 "
                                    "is not UTF-8; expected UTF-8 text"));
    EXPECT_THAT(e.what(), HasSubstr("iconv -f latin1 -t utf-8"));
  }
}

}  // namespace
}  // namespace fmea::semantics
