// printable(): how error messages quote bytes of a file.
#include <gtest/gtest.h>

#include <string>

#include "engine/error.hpp"

namespace epc {
namespace {

using namespace std::string_literals;

TEST(Printable, KeepsPrintableAsciiAndUtf8) {
  EXPECT_EQ(printable("P_rect_02: 7.2e+02"), "P_rect_02: 7.2e+02");
  EXPECT_EQ(printable("Stra\xc3\x9f" "e \xe2\x82\xac \xf0\x9f\x9a\x97"), "Stra\xc3\x9f" "e \xe2\x82\xac \xf0\x9f\x9a\x97");
}

TEST(Printable, EscapesControlsInvalidUtf8AndBackslashes) {
  EXPECT_EQ(printable("a\x01" "b\x7f" "c\td\n"), "a\\x01b\\x7fc\\x09d\\x0a");
  EXPECT_EQ(printable("nul\0in"s), "nul\\x00in");
  EXPECT_EQ(printable("\xff\xfe"), "\\xff\\xfe");                     // never UTF-8
  EXPECT_EQ(printable("\xc0\xaf"), "\\xc0\\xaf");                     // overlong '/'
  EXPECT_EQ(printable("\xed\xa0\x80"), "\\xed\\xa0\\x80");             // a UTF-16 surrogate
  EXPECT_EQ(printable("\xc2\x85"), "\\xc2\\x85");                     // C1 control NEL
  EXPECT_EQ(printable("\xe2\x82"), "\\xe2\\x82");                     // sequence cut short
  EXPECT_EQ(printable("C:\\x01"), "C:\\\\x01");  // a literal backslash cannot pass for an escape
}

TEST(Printable, CutsLongTextAtMaxBytes) {
  EXPECT_EQ(printable(std::string(300, 'x'), 10), "xxxxxxxxxx...");
  EXPECT_EQ(printable("ab\xe2\x82\xac", 3), "ab\\xe2...");  // a sequence cut by the limit is escaped
  EXPECT_EQ(printable("abc", 3), "abc");
}

}  // namespace
}  // namespace epc
