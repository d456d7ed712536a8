// Internal test of the UTF-8 check and the Windows-1252 conversion (src/text_encoding.hpp).
#include <gtest/gtest.h>

#include <string>

#include "protocol/dbc/src/text_encoding.hpp"

namespace agw::protocol::dbc::detail {
namespace {

TEST(FindInvalidUtf8, AcceptsWellFormedSequences) {
  const std::string text = "ascii \u00B0 \u20AC \U0001F600 \U0010FFFF";
  EXPECT_EQ(find_invalid_utf8(text), text.size());
  EXPECT_EQ(find_invalid_utf8(""), 0u);
}

TEST(FindInvalidUtf8, FindsTheFirstBadByte) {
  EXPECT_EQ(find_invalid_utf8("ab\xB0"
                              "c"),
            2u);                                             // lone continuation (cp1252 °)
  EXPECT_EQ(find_invalid_utf8("a\xC3"), 1u);                 // truncated
  EXPECT_EQ(find_invalid_utf8("a\xC0\xAF"), 1u);             // overlong '/'
  EXPECT_EQ(find_invalid_utf8("\xE0\x80\xAF"), 0u);          // overlong, 3 bytes
  EXPECT_EQ(find_invalid_utf8("\xED\xA0\x80"), 0u);          // surrogate U+D800
  EXPECT_EQ(find_invalid_utf8("\xF4\x90\x80\x80"), 0u);      // above U+10FFFF
  EXPECT_EQ(find_invalid_utf8("\xF8\x88\x80\x80\x80"), 0u);  // 5-byte form
  EXPECT_EQ(find_invalid_utf8("ok \xE2\x82"
                              "x"),
            3u);  // bad third byte
  EXPECT_EQ(find_invalid_utf8("M\xFC"
                              "nchen"),
            1u);  // cp1252 ü
}

TEST(Cp1252, ConvertsEveryByte) {
  std::string out;
  append_cp1252_as_utf8(out, "a\x80\x8A\x9F\xA0\xB0\xFF");
  EXPECT_EQ(out, "a\u20AC\u0160\u0178\u00A0\u00B0\u00FF");
  // Undefined bytes map to the C1 control of the same value: nothing is lost.
  out.clear();
  append_cp1252_as_utf8(out, "\x81\x8D\x8F\x90\x9D");
  EXPECT_EQ(out, "\u0081\u008D\u008F\u0090\u009D");
  EXPECT_EQ(find_invalid_utf8(out), out.size());
}

TEST(Cp1252, AllBytesGiveValidUtf8) {
  std::string all;
  for (int c = 1; c < 256; ++c)
    all.push_back(static_cast<char>(c));
  std::string out;
  append_cp1252_as_utf8(out, all);
  EXPECT_EQ(find_invalid_utf8(out), out.size());
  EXPECT_GT(out.size(), all.size());  // 128 two- or three-byte sequences
}

}  // namespace
}  // namespace agw::protocol::dbc::detail
