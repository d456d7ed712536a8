// The IIO scan record format: *_type strings as the kernel prints them
// (iio_show_fixed_type: "%s:%c%d/%dX%d>>%u" with repeat, "%s:%c%d/%d>>%u" without), value
// decoding, and the record layout rule of iio_compute_scan_bytes().
#include "gateway/source/hw/scan_format.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cstring>
#include <vector>

#include "gateway/source/hw/hw_status.hpp"

namespace agw::gateway::source::hw {
namespace {

struct TypeCase {
  const char* text;
  ScanType want;
};

TEST(ScanType, ParsesKernelFormats) {
  const TypeCase cases[] = {
      {"le:s12/16>>4", {false, true, 12, 16, 4, 1}},
      {"be:u16/16>>0", {true, false, 16, 16, 0, 1}},
      {"le:s64/64>>0\n", {false, true, 64, 64, 0, 1}},  // in_timestamp, with sysfs newline
      {"be:s14/16X2>>2", {true, true, 14, 16, 2, 2}},
      {"le:u24/32>>8", {false, false, 24, 32, 8, 1}},
      {"le:u8/8>>0", {false, false, 8, 8, 0, 1}},
  };
  for (const auto& c : cases) {
    auto t = parse_scan_type(c.text);
    ASSERT_TRUE(t.has_value()) << c.text;
    EXPECT_EQ(*t, c.want) << c.text;
  }
}

TEST(ScanType, RejectsEverythingElse) {
  for (const char* bad :
       {"", "le:s12/16", "xe:s12/16>>4", "le:x12/16>>4", "le:s12/12>>0", "le:s17/16>>0",
        "le:s12/16>>5", "le:s0/16>>0", "le:s12/16X0>>0", "le:s12/16>>4 junk", "le:f32/32>>0",
        "LE:s12/16>>4", "le:s12/16>>", "le:s-12/16>>4"}) {
    auto t = parse_scan_type(bad);
    ASSERT_FALSE(t.has_value()) << "accepted '" << bad << "'";
    EXPECT_EQ(t.error(), make_error_code(HwErrc::kScanTypeInvalid));
  }
}

std::int64_t decode(const char* type, std::vector<std::uint8_t> bytes, unsigned element = 0) {
  auto t = parse_scan_type(type);
  EXPECT_TRUE(t.has_value()) << type;
  std::vector<std::byte> b(bytes.size());
  std::memcpy(b.data(), bytes.data(), bytes.size());
  return decode_scan_value(*t, b.data(), element);
}

TEST(ScanType, DecodesSignedShiftedAndBigEndian) {
  // le:s12/16>>4 — a 12-bit two's-complement value in the top 12 bits of a little-endian word;
  // the low nibble is whatever the ADC left there.
  EXPECT_EQ(decode("le:s12/16>>4", {0xF0, 0xFF}), -1);
  EXPECT_EQ(decode("le:s12/16>>4", {0xF5, 0x7F}), 2047);
  EXPECT_EQ(decode("le:s12/16>>4", {0x0A, 0x80}), -2048);
  EXPECT_EQ(decode("le:s12/16>>4", {0x10, 0x00}), 1);
  // be:u16/16>>0 — most significant byte first
  EXPECT_EQ(decode("be:u16/16>>0", {0x12, 0x34}), 0x1234);
  EXPECT_EQ(decode("be:u16/16>>0", {0xFF, 0xFF}), 65535);
  // be:s14/16>>2: −100 = 0x3F9C in 14 bits, stored as 0xFE70
  EXPECT_EQ(decode("be:s14/16>>2", {0xFE, 0x70}), -100);
  // unused high bits are masked off
  EXPECT_EQ(decode("le:u10/16>>0", {0x05, 0xFC}), 5);
  // 24 of 32 bits, shifted
  EXPECT_EQ(decode("le:s24/32>>8", {0xAA, 0x00, 0x00, 0x80}), -8388608);
  // s64 timestamp
  const std::int64_t ts = -123456789012LL;
  std::vector<std::uint8_t> b(8);
  for (int i = 0; i < 8; ++i)
    b[i] = static_cast<std::uint8_t>(static_cast<std::uint64_t>(ts) >> (8 * i));
  EXPECT_EQ(decode("le:s64/64>>0", b), ts);
  // repeat: the second of two big-endian elements
  EXPECT_EQ(decode("be:s16/16X2>>0", {0x00, 0x01, 0xFF, 0xFE}, 1), -2);
}

std::vector<std::size_t> layout(std::vector<std::pair<std::uint32_t, const char*>> in,
                                std::size_t& bytes) {
  std::vector<ScanSlot> slots;
  for (auto [idx, type] : in)
    slots.push_back({idx, *parse_scan_type(type), 0});
  auto r = compute_scan_layout(slots);
  EXPECT_TRUE(r.has_value());
  bytes = r.value_or(0);
  std::vector<std::size_t> off;
  for (auto& s : slots)
    off.push_back(s.offset);
  return off;
}

TEST(ScanLayout, AlignsEachElementToItsSizeAndPadsToTheLargest) {
  std::size_t bytes = 0;
  // u8, u16, u32, timestamp: 0, 2 (aligned up from 1), 4, 8; 16 bytes.
  EXPECT_EQ(
      layout({{0, "le:u8/8>>0"}, {1, "le:u16/16>>0"}, {2, "le:u32/32>>0"}, {3, "le:s64/64>>0"}},
             bytes),
      (std::vector<std::size_t>{0, 2, 4, 8}));
  EXPECT_EQ(bytes, 16u);
  // four 16-bit channels + timestamp: the timestamp starts at 8, record 16 bytes.
  EXPECT_EQ(layout({{0, "le:s12/16>>4"},
                    {1, "be:u16/16>>0"},
                    {2, "be:s14/16>>2"},
                    {3, "le:u10/16>>0"},
                    {4, "le:s64/64>>0"}},
                   bytes),
            (std::vector<std::size_t>{0, 2, 4, 6, 8}));
  EXPECT_EQ(bytes, 16u);
  // three 16-bit channels + timestamp: a 2-byte hole before the timestamp.
  EXPECT_EQ(
      layout({{0, "le:s16/16>>0"}, {1, "le:s16/16>>0"}, {2, "le:s16/16>>0"}, {3, "le:s64/64>>0"}},
             bytes),
      (std::vector<std::size_t>{0, 2, 4, 8}));
  EXPECT_EQ(bytes, 16u);
  // no timestamp: u32 then u8 → padded to a multiple of 4.
  EXPECT_EQ(layout({{0, "le:u32/32>>0"}, {1, "le:u8/8>>0"}}, bytes),
            (std::vector<std::size_t>{0, 4}));
  EXPECT_EQ(bytes, 8u);
  // order follows the scan index, not the order of the slots
  EXPECT_EQ(layout({{5, "le:s64/64>>0"}, {0, "le:s16/16>>0"}, {2, "le:s16/16>>0"}}, bytes),
            (std::vector<std::size_t>{8, 0, 2}));
  EXPECT_EQ(bytes, 16u);
  // a repeat count makes one element of storage·repeat bytes
  EXPECT_EQ(layout({{0, "le:s16/16X4>>0"}, {1, "le:u16/16>>0"}}, bytes),
            (std::vector<std::size_t>{0, 8}));
  EXPECT_EQ(bytes, 16u);
  // An odd repeat (3 × 2 bytes): the kernel's ALIGN() bit-mask gives ALIGN(2, 6) = 2 and
  // ALIGN(8, 6) = 8 (a true round-up would say 6 and 12); the decoder must find the data where
  // the kernel put it.
  EXPECT_EQ(layout({{0, "le:u16/16>>0"}, {1, "le:s16/16X3>>0"}}, bytes),
            (std::vector<std::size_t>{0, 2}));
  EXPECT_EQ(bytes, 8u);
}

TEST(ScanLayout, RejectsDuplicateIndices) {
  std::vector<ScanSlot> slots = {{1, *parse_scan_type("le:s16/16>>0"), 0},
                                 {1, *parse_scan_type("le:s16/16>>0"), 0}};
  auto r = compute_scan_layout(slots);
  ASSERT_FALSE(r.has_value());
  EXPECT_EQ(r.error(), make_error_code(HwErrc::kScanTypeInvalid));
}

}  // namespace
}  // namespace agw::gateway::source::hw
