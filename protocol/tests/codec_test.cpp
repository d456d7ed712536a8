// Black-box tests of the signal codec on hand-built messages (no parser needed).
#include "protocol/codec.hpp"

#include <gtest/gtest.h>

#include <array>
#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <optional>
#include <vector>

#include "protocol/tests/signal_builder.hpp"

namespace agw::protocol {
namespace {

using dbc::ByteOrder;
using dbc::MuxRole;
using dbc::ValueType;

using test::make_signal;

dbc::Message make_message(std::uint32_t size, std::vector<dbc::Signal> signals) {
  dbc::Message m;
  m.id = 0x123;
  m.name = "Test";
  m.size = size;
  m.signals = std::move(signals);
  return m;
}

MessageCodec build(const dbc::Message& m) {
  auto c = MessageCodec::build(m);
  EXPECT_TRUE(c.has_value()) << (c ? "" : to_string(c.error().code));
  return std::move(*c);
}

SignalHandle handle(const MessageCodec& c, std::string_view name) {
  auto h = c.find_signal(name);
  EXPECT_TRUE(h.has_value()) << name;
  return h.value_or(SignalHandle{});
}

// The motohawk.dbc message of cantools (its worked example is in can-facts.md); the expected
// values are cantools' decode of these payloads (cantools-expected/motohawk.dbc.expected.json).
dbc::Message motohawk() {
  return make_message(
      8,
      {make_signal("Enable", 7, 1, ByteOrder::kBigEndian),
       make_signal("AverageRadius", 6, 6, ByteOrder::kBigEndian, false, 0.1, 0, 0, 5),
       make_signal("Temperature", 0, 12, ByteOrder::kBigEndian, true, 0.01, 250, 229.52, 270.47)});
}

TEST(Codec, MotorolaWorkedExampleFromCanFacts) {
  const MessageCodec c = build(motohawk());
  const std::array<std::uint8_t, 8> data = {0x80, 0x4A, 0x0F, 0, 0, 0, 0, 0};
  const auto temp = handle(c, "Temperature");
  EXPECT_EQ(c.decode_raw(temp, data).value(), 592u);  // 0x4A << 3
  // 592 · 0.01 + 250 in double arithmetic, the same expression cantools evaluates.
  EXPECT_DOUBLE_EQ(c.decode_physical(temp, data).value(), 255.92);
  EXPECT_EQ(c.decode_raw(handle(c, "Enable"), data).value(), 1u);
  EXPECT_EQ(c.signal_bits(temp),
            (std::vector<std::uint32_t>{0, 15, 14, 13, 12, 11, 10, 9, 8, 23, 22, 21}));
}

TEST(Codec, MotohawkMatchesCantools) {
  const MessageCodec c = build(motohawk());
  struct Case {
    std::array<std::uint8_t, 8> data;
    double enable, radius, temperature;
  };
  // First three frames of cantools-expected/motohawk.dbc.expected.json.
  const Case cases[] = {
      {{0x06, 0x7e, 0x7d, 0x0c, 0xb6, 0xad, 0xb0, 0xff}, 0.0, 0.30000000000000004, 260.11},
      {{0xc4, 0xf1, 0xda, 0xb9, 0xa2, 0x4e, 0x83, 0xc0}, 1.0, 3.4000000000000004, 269.34},
      {{0x3d, 0x7b, 0x06, 0xfe, 0x3b, 0x31, 0x59, 0x2d}, 0.0, 3.0, 239.36},
  };
  for (const Case& k : cases) {
    EXPECT_EQ(c.decode_physical(handle(c, "Enable"), k.data).value(), k.enable);
    EXPECT_EQ(c.decode_physical(handle(c, "AverageRadius"), k.data).value(), k.radius);
    EXPECT_EQ(c.decode_physical(handle(c, "Temperature"), k.data).value(), k.temperature);
  }
}

TEST(Codec, IntelSignedAcrossBytes) {
  const MessageCodec c = build(
      make_message(8, {make_signal("Turns", 32, 14, ByteOrder::kLittleEndian, true),
                       make_signal("Velocity", 46, 18, ByteOrder::kLittleEndian, true, 0.5, 0)}));
  std::array<std::uint8_t, 8> data{};
  const auto turns = handle(c, "Turns");
  const auto vel = handle(c, "Velocity");
  ASSERT_EQ(c.encode_raw(turns, static_cast<std::uint64_t>(-5), data).value(),
            EncodeStatus::kExact);
  ASSERT_TRUE(c.encode_physical(vel, -1234.5, data).has_value());
  EXPECT_EQ(static_cast<std::int64_t>(c.decode_raw(turns, data).value()), -5);
  EXPECT_EQ(c.decode_physical(vel, data).value(), -1234.5);
  // -5 in 14 bits = 0x3FFB at bit 32: bytes 4..5 = FB 3F (bit 46.. belongs to Velocity).
  EXPECT_EQ(data[4], 0xFB);
  EXPECT_EQ(data[5] & 0x3F, 0x3F);
}

TEST(Codec, SixtyFourBitSignalsAndNineByteSpans) {
  // 64-bit aligned Intel and Motorola, and unaligned ones that touch 9 bytes of an FD frame.
  const MessageCodec c =
      build(make_message(24, {make_signal("LeAligned", 0, 64),
                              make_signal("BeUnaligned", 67, 64, ByteOrder::kBigEndian)}));
  const MessageCodec c2 =
      build(make_message(16, {make_signal("LeUnaligned", 3, 64, ByteOrder::kLittleEndian, true)}));
  std::array<std::uint8_t, 24> data{};
  const std::uint64_t a = 0x0123456789ABCDEFull;
  const std::uint64_t b = 0xFEDCBA9876543210ull;
  ASSERT_TRUE(c.encode_raw(handle(c, "LeAligned"), a, data).has_value());
  ASSERT_TRUE(c.encode_raw(handle(c, "BeUnaligned"), b, data).has_value());
  EXPECT_EQ(c.decode_raw(handle(c, "LeAligned"), data).value(), a);
  EXPECT_EQ(c.decode_raw(handle(c, "BeUnaligned"), data).value(), b);
  EXPECT_EQ(data[0], 0xEF);  // Intel: LSB first
  std::array<std::uint8_t, 16> d2{};
  const auto le = handle(c2, "LeUnaligned");
  ASSERT_TRUE(c2.encode_raw(le, static_cast<std::uint64_t>(std::int64_t{-2}), d2).has_value());
  EXPECT_EQ(static_cast<std::int64_t>(c2.decode_raw(le, d2).value()), -2);
  EXPECT_EQ(d2[0], 0xF0);  // bits 3..7 of byte 0 hold the low bits (…11110), bits 0..2 untouched
  EXPECT_EQ(d2[8], 0x07);  // the top 3 bits spill into byte 8
}

TEST(Codec, FloatSignals) {
  dbc::Signal f32 = make_signal("F32", 0, 32);
  f32.value_type = ValueType::kFloat32;
  dbc::Signal f64 = make_signal("F64", 32, 64, ByteOrder::kLittleEndian, false, 2.0, 1.0);
  f64.value_type = ValueType::kFloat64;
  const MessageCodec c = build(make_message(12, {f32, f64}));
  std::array<std::uint8_t, 12> data{};
  ASSERT_TRUE(c.encode_physical(handle(c, "F32"), 3.5f, data).has_value());
  ASSERT_TRUE(c.encode_physical(handle(c, "F64"), 7.0, data).has_value());  // raw (7-1)/2 = 3
  EXPECT_EQ(c.decode_raw(handle(c, "F32"), data).value(), std::bit_cast<std::uint32_t>(3.5f));
  EXPECT_EQ(c.decode_raw(handle(c, "F64"), data).value(), std::bit_cast<std::uint64_t>(3.0));
  EXPECT_EQ(c.decode_physical(handle(c, "F64"), data).value(), 7.0);
  // NaN passes through a float signal without a range.
  ASSERT_TRUE(c.encode_physical(handle(c, "F32"), std::nan(""), data).has_value());
  EXPECT_TRUE(std::isnan(c.decode_physical(handle(c, "F32"), data).value()));
  // float32 overflow is out of range, not a silent infinity.
  EXPECT_EQ(c.encode_physical(handle(c, "F32"), 1e300, data).error().code, CodecErrc::kOutOfRange);
}

TEST(Codec, ShortFramesAreReportedNotOverread) {
  const MessageCodec c =
      build(make_message(8, {make_signal("Low", 0, 8), make_signal("High", 56, 8),
                             make_signal("Be", 15, 16, ByteOrder::kBigEndian)}));
  const std::array<std::uint8_t, 3> data = {0x11, 0x22, 0x33};
  EXPECT_EQ(c.decode_raw(handle(c, "Low"), std::span(data)).value(), 0x11u);
  EXPECT_EQ(c.decode_raw(handle(c, "Be"), std::span(data)).value(), 0x2233u);
  const auto high = c.decode_raw(handle(c, "High"), std::span(data));
  ASSERT_FALSE(high.has_value());
  EXPECT_EQ(high.error().code, CodecErrc::kSignalOutsidePayload);
  std::array<std::uint8_t, 3> out = {0xAA, 0xBB, 0xCC};
  EXPECT_EQ(c.encode_raw(handle(c, "High"), 1, out).error().code, CodecErrc::kSignalOutsidePayload);
  ASSERT_TRUE(c.encode_raw(handle(c, "Be"), 0x1234, out).has_value());
  EXPECT_EQ(out, (std::array<std::uint8_t, 3>{0xAA, 0x12, 0x34}));

  // Whole-frame decode refuses by default and lists the missing signal when allowed.
  EXPECT_EQ(c.decode(data).error().code, CodecErrc::kSignalOutsidePayload);
  const auto partial = c.decode(data, {.allow_truncated = true});
  ASSERT_TRUE(partial.has_value());
  EXPECT_EQ(partial->signals.size(), 2u);
  ASSERT_EQ(partial->truncated.size(), 1u);
  EXPECT_EQ(partial->truncated[0], handle(c, "High"));
  EXPECT_TRUE(partial->length_mismatch);
}

TEST(Codec, FdFrameOf64Bytes) {
  const MessageCodec c = build(make_message(
      64, {make_signal("Last", 504, 8), make_signal("BeLast", 511, 8, ByteOrder::kBigEndian)}));
  std::array<std::uint8_t, 64> data{};
  data[63] = 0x5A;
  EXPECT_EQ(c.decode_raw(handle(c, "Last"), data).value(), 0x5Au);
  EXPECT_EQ(c.decode_raw(handle(c, "BeLast"), data).value(), 0x5Au);
  // Bits beyond 64 bytes can never be read: refused when the codec is built.
  const auto beyond = MessageCodec::build(make_message(64, {make_signal("X", 505, 8)}));
  ASSERT_FALSE(beyond.has_value());
  EXPECT_EQ(beyond.error().code, CodecErrc::kSignalBeyondFdFrame);
}

TEST(Codec, EncodeRoundsToNearestAndChecksRange) {
  // Like AngleData.Angle: 16 bit, 0.01 deg, [0|359.99], VAL_ 65535 "SNA".
  dbc::Signal angle =
      make_signal("Angle", 16, 16, ByteOrder::kLittleEndian, false, 0.01, 0, 0, 359.99);
  angle.choices = {{65535, "SNA"}};
  const MessageCodec c = build(make_message(8, {angle}));
  const auto h = handle(c, "Angle");
  std::array<std::uint8_t, 8> data{};
  EXPECT_EQ(c.encode_physical(h, 123.456, data).value(), EncodeStatus::kExact);
  EXPECT_EQ(c.decode_raw(h, data).value(), 12346u);  // 12345.6 rounds up
  EXPECT_EQ(c.encode_physical(h, 123.454, data).value(), EncodeStatus::kExact);
  EXPECT_EQ(c.decode_raw(h, data).value(), 12345u);
  EXPECT_EQ(c.encode_physical(h, 359.994, data).value(), EncodeStatus::kExact);  // → 359.99
  EXPECT_EQ(c.decode_raw(h, data).value(), 35999u);

  // 360.0 is above max: strict refuses and leaves the frame alone; clamp writes max.
  const auto before = data;
  EXPECT_EQ(c.encode_physical(h, 360.0, data).error().code, CodecErrc::kOutOfRange);
  EXPECT_EQ(data, before);
  EXPECT_EQ(c.encode_physical(h, 360.0, data, RangePolicy::kClamp).value(), EncodeStatus::kClamped);
  EXPECT_EQ(c.decode_raw(h, data).value(), 35999u);
  EXPECT_EQ(c.encode_physical(h, -1.0, data, RangePolicy::kClamp).value(), EncodeStatus::kClamped);
  EXPECT_EQ(c.decode_raw(h, data).value(), 0u);
  // A VAL_ raw value is accepted outside [min, max].
  EXPECT_EQ(c.encode_physical(h, 655.35, data).value(), EncodeStatus::kExact);
  EXPECT_EQ(c.decode_raw(h, data).value(), 65535u);
  EXPECT_EQ(*c.choice_text(h, 65535), "SNA");
  EXPECT_EQ(c.find_choice(h, "SNA").value(), 65535u);
  EXPECT_EQ(c.find_choice(h, "NOPE").error().code, CodecErrc::kUnknownChoice);
  EXPECT_EQ(c.encode_physical(h, std::nan(""), data).error().code, CodecErrc::kNotANumber);
  EXPECT_EQ(c.encode_physical(h, std::numeric_limits<double>::infinity(), data, RangePolicy::kClamp)
                .value(),
            EncodeStatus::kClamped);
  EXPECT_EQ(c.decode_raw(h, data).value(), 35999u);
}

TEST(Codec, RawEncodeChecksTheBits) {
  const MessageCodec c = build(make_message(
      8, {make_signal("U4", 8, 4), make_signal("S8", 16, 8, ByteOrder::kLittleEndian, true)}));
  std::array<std::uint8_t, 8> data{};
  EXPECT_EQ(c.encode_raw(handle(c, "U4"), 16, data).error().code, CodecErrc::kOutOfRange);
  EXPECT_EQ(c.encode_raw(handle(c, "U4"), 16, data, RangePolicy::kClamp).value(),
            EncodeStatus::kClamped);
  EXPECT_EQ(c.decode_raw(handle(c, "U4"), data).value(), 15u);
  // Signed raw values are sign-extended patterns: 200 does not fit int8, -128 does.
  EXPECT_EQ(c.encode_raw(handle(c, "S8"), 200, data).error().code, CodecErrc::kOutOfRange);
  ASSERT_TRUE(c.encode_raw(handle(c, "S8"), static_cast<std::uint64_t>(std::int64_t{-128}), data));
  EXPECT_EQ(data[2], 0x80);
  EXPECT_EQ(c.to_physical(handle(c, "S8"), c.decode_raw(handle(c, "S8"), data).value()), -128.0);
}

TEST(Codec, NegativeFactorRange) {
  // A negative factor (as in cantools' test files): [min|max] are physical values, so the
  // raw range runs the other way.
  const MessageCodec c = build(make_message(
      2, {make_signal("Neg", 0, 8, ByteOrder::kLittleEndian, false, -0.5, 10, -117.5, 10)}));
  const auto h = handle(c, "Neg");
  std::array<std::uint8_t, 2> data{};
  ASSERT_TRUE(c.encode_physical(h, -117.5, data).has_value());  // raw 255
  EXPECT_EQ(c.decode_raw(h, data).value(), 255u);
  EXPECT_EQ(c.encode_physical(h, 10.5, data).error().code, CodecErrc::kOutOfRange);
  EXPECT_EQ(c.encode_physical(h, 10.5, data, RangePolicy::kClamp).value(), EncodeStatus::kClamped);
  EXPECT_EQ(c.decode_physical(h, data).value(), 10.0);
}

dbc::Message cal_command() {
  // CalCommand of dbc/angle_gateway.dbc, built by hand.
  dbc::Signal command = make_signal("Command", 0, 8);
  command.mux_role = MuxRole::kMultiplexor;
  command.choices = {{1, "START_CALIBRATION"}, {2, "ABORT"}, {3, "ADD_POINT"}, {12, "SEND_KEY"}};
  auto muxed = [](dbc::Signal s, std::uint64_t value) {
    s.mux_role = MuxRole::kMultiplexed;
    s.mux_value = value;
    return s;
  };
  return make_message(
      8,
      {command, muxed(make_signal("Method", 8, 8, ByteOrder::kLittleEndian, false, 1, 0, 0, 2), 1),
       muxed(make_signal("Revolutions", 16, 8, ByteOrder::kLittleEndian, false, 1, 0, 0, 100), 1),
       muxed(make_signal("ReferenceAngle", 8, 16, ByteOrder::kLittleEndian, false, 0.01, 0, 0,
                         359.99),
             3),
       muxed(make_signal("Key", 15, 32, ByteOrder::kBigEndian), 12)});
}

TEST(Codec, MultiplexedSignalsFollowTheirSwitch) {
  const MessageCodec c = build(cal_command());
  std::array<std::uint8_t, 8> data{};
  const auto cmd = handle(c, "Command");
  const auto method = handle(c, "Method");
  const auto ref = handle(c, "ReferenceAngle");
  const auto key = handle(c, "Key");
  // Encoding a muxed signal before its switch selects it is refused.
  EXPECT_EQ(c.encode_physical(method, 1, data).error().code, CodecErrc::kInactiveSignal);
  ASSERT_TRUE(c.encode_raw(cmd, 1, data));
  ASSERT_TRUE(c.encode_physical(method, 2, data));
  EXPECT_EQ(c.decode_physical(method, data).value(), 2.0);
  EXPECT_EQ(c.decode_physical(ref, data).error().code, CodecErrc::kInactiveSignal);
  EXPECT_FALSE(c.is_active(ref, data).value());

  ASSERT_TRUE(c.encode_raw(cmd, 12, data));
  ASSERT_TRUE(c.encode_raw(key, 0xDEADBEEF, data));
  EXPECT_EQ(data[1], 0xDE);  // big-endian key, byte 1 first
  EXPECT_EQ(data[4], 0xEF);
  const auto frame = c.decode(data);
  ASSERT_TRUE(frame.has_value());
  ASSERT_EQ(frame->signals.size(), 2u);
  EXPECT_EQ(frame->signals[0].signal->name, "Command");
  EXPECT_EQ(*frame->signals[0].choice, "SEND_KEY");
  EXPECT_EQ(frame->signals[1].raw, 0xDEADBEEFu);
  EXPECT_FALSE(frame->has_unused_mux_value());
}

TEST(Codec, MuxValueWithoutSignalsIsADistinctResult) {
  const MessageCodec c = build(cal_command());
  const std::array<std::uint8_t, 8> data = {2, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF};  // ABORT
  const auto frame = c.decode(data);
  ASSERT_TRUE(frame.has_value());
  ASSERT_EQ(frame->signals.size(), 1u);  // only the switch: no garbage from the 0xFF bytes
  ASSERT_TRUE(frame->has_unused_mux_value());
  EXPECT_EQ(frame->unused_mux_values[0].value, 2);
  EXPECT_EQ(frame->unused_mux_values[0].switch_signal, handle(c, "Command"));
}

TEST(Codec, ExtendedMultiplexingCascaded) {
  // cantools issue_184_extended_mux_cascaded.dbc: MUX_A M; muxed_A_2_MUX_B m2M switched by MUX_A
  // 2; muxed_B_0 / muxed_B_1 switched by muxed_A_2_MUX_B 0 / 1 (SG_MUL_VAL_).
  auto s = [](std::string n, std::uint32_t start, MuxRole role, std::string sw, std::uint64_t lo) {
    dbc::Signal x = make_signal(std::move(n), start, 8, ByteOrder::kLittleEndian, true);
    x.mux_role = role;
    x.mux_value = lo;
    if (!sw.empty()) x.extended_mux = {{std::move(sw), {{lo, lo}}}};
    return x;
  };
  const MessageCodec c =
      build(make_message(8, {s("MUX_A", 0, MuxRole::kMultiplexor, "", 0),
                             s("muxed_A_1", 8, MuxRole::kMultiplexed, "MUX_A", 1),
                             s("muxed_A_2_MUX_B", 8, MuxRole::kMultiplexedMultiplexor, "MUX_A", 2),
                             s("muxed_B_0", 16, MuxRole::kMultiplexed, "muxed_A_2_MUX_B", 0),
                             s("muxed_B_1", 24, MuxRole::kMultiplexed, "muxed_A_2_MUX_B", 1)}));
  const std::array<std::uint8_t, 8> data = {2, 1, 0x11, 0x22, 0, 0, 0, 0};
  const auto frame = c.decode(data);
  ASSERT_TRUE(frame.has_value());
  std::vector<std::string> names;
  for (const auto& d : frame->signals)
    names.push_back(d.signal->name);
  EXPECT_EQ(names, (std::vector<std::string>{"MUX_A", "muxed_A_2_MUX_B", "muxed_B_1"}));
  EXPECT_EQ(c.decode_raw(handle(c, "muxed_B_0"), data).error().code, CodecErrc::kInactiveSignal);
  EXPECT_EQ(c.decode_raw(handle(c, "muxed_B_1"), data).value(), 0x22u);
  // MUX_A = 1 disables the whole B level even though byte 1 still says 1.
  const std::array<std::uint8_t, 8> other = {1, 1, 0x11, 0x22, 0, 0, 0, 0};
  EXPECT_FALSE(c.is_active(handle(c, "muxed_B_1"), other).value());
}

TEST(Codec, ExtendedMultiplexingRanges) {
  dbc::Signal mux = make_signal("MUX", 0, 8);
  mux.mux_role = MuxRole::kMultiplexor;
  dbc::Signal sig = make_signal("muxed_0_3_4_5", 8, 8);
  sig.mux_role = MuxRole::kMultiplexed;
  sig.extended_mux = {{"MUX", {{0, 0}, {3, 5}}}};
  const MessageCodec c = build(make_message(8, {mux, sig}));
  const auto h = handle(c, "muxed_0_3_4_5");
  for (std::uint8_t v = 0; v < 8; ++v) {
    const std::array<std::uint8_t, 8> data = {v, 0, 0, 0, 0, 0, 0, 0};
    EXPECT_EQ(c.is_active(h, data).value(), v == 0 || (v >= 3 && v <= 5)) << int(v);
  }
}

TEST(Codec, OverlappingSignalsAreEachDecodedFromTheirOwnBits) {
  // cantools issue_63.dbc: MaxRes 32|16 and HtrRes 40|16 share byte 5, a bug in the file (the
  // parser warns about it); each signal still reads its own bits, as cantools decodes them.
  const MessageCodec c =
      build(make_message(8, {make_signal("MaxRes", 32, 16), make_signal("HtrRes", 40, 16)}));
  const std::array<std::uint8_t, 8> data = {0, 0, 0, 0, 0x11, 0x22, 0x33, 0};
  const auto frame = c.decode(data);
  ASSERT_TRUE(frame.has_value());
  ASSERT_EQ(frame->signals.size(), 2u);
  EXPECT_EQ(frame->signals[0].raw, 0x2211u);
  EXPECT_EQ(frame->signals[1].raw, 0x3322u);
  // The same through a short frame (the general path): the bits that are there.
  const std::array<std::uint8_t, 7> seven = {0, 0, 0, 0, 0x11, 0x22, 0x33};
  const auto short_frame = c.decode(seven);
  ASSERT_TRUE(short_frame.has_value());
  EXPECT_EQ(short_frame->signals[0].raw, 0x2211u);
  EXPECT_EQ(short_frame->signals[1].raw, 0x3322u);
  // Across byte orders: Motorola 7|16@0 holds bytes 0..1 and Intel 8|8 byte 1.
  const MessageCodec mixed = build(
      make_message(8, {make_signal("Be", 7, 16, ByteOrder::kBigEndian), make_signal("Le", 8, 8)}));
  const std::array<std::uint8_t, 8> bytes = {0xAB, 0xCD, 0, 0, 0, 0, 0, 0};
  const auto both = mixed.decode(bytes);
  ASSERT_TRUE(both.has_value());
  ASSERT_EQ(both->signals.size(), 2u);
  EXPECT_EQ(both->signals[0].raw, 0xABCDu);
  EXPECT_EQ(both->signals[1].raw, 0xCDu);
  // A whole-frame encode writes in DBC order: where signals share bits, the later one's bits win.
  std::array<std::uint8_t, 8> out{};
  const std::vector<SignalValue> values = {{handle(c, "MaxRes"), 0xFFFF}, {handle(c, "HtrRes"), 0}};
  ASSERT_TRUE(c.encode(values, out).has_value());
  EXPECT_EQ(out, (std::array<std::uint8_t, 8>{0, 0, 0, 0, 0xFF, 0, 0, 0}));
}

TEST(Codec, BuildRejectsInvalidLayouts) {
  auto code = [](dbc::Message m) { return MessageCodec::build(m).error().code; };
  EXPECT_EQ(code(make_message(8, {make_signal("Zero", 0, 0)})), CodecErrc::kInvalidSignalLength);
  EXPECT_EQ(code(make_message(8, {make_signal("Long", 0, 65)})), CodecErrc::kInvalidSignalLength);
  dbc::Signal f = make_signal("F", 0, 16);
  f.value_type = ValueType::kFloat32;
  EXPECT_EQ(code(make_message(8, {f})), CodecErrc::kInvalidFloatLength);
  dbc::Signal orphan = make_signal("Orphan", 8, 8);
  orphan.mux_role = MuxRole::kMultiplexed;
  EXPECT_EQ(code(make_message(8, {orphan})), CodecErrc::kMuxWithoutSwitch);
  orphan.extended_mux = {{"Nobody", {{1, 1}}}};
  EXPECT_EQ(code(make_message(8, {orphan})), CodecErrc::kUnknownSwitch);
  EXPECT_EQ(code(make_message(65, {})), CodecErrc::kInvalidMessageSize);
  // Two mNM switches that switch each other.
  dbc::Signal a = make_signal("A", 0, 8);
  a.mux_role = MuxRole::kMultiplexedMultiplexor;
  a.extended_mux = {{"B", {{1, 1}}}};
  dbc::Signal b = make_signal("B", 8, 8);
  b.mux_role = MuxRole::kMultiplexedMultiplexor;
  b.extended_mux = {{"A", {{1, 1}}}};
  EXPECT_EQ(code(make_message(8, {a, b})), CodecErrc::kMuxCycle);
}

TEST(Codec, HandlesAreChecked) {
  const MessageCodec c = build(motohawk());
  const std::array<std::uint8_t, 8> data{};
  EXPECT_EQ(c.decode_raw(SignalHandle{}, data).error().code, CodecErrc::kInvalidHandle);
  EXPECT_EQ(c.find_signal("Nope").error().code, CodecErrc::kUnknownSignal);
  EXPECT_FALSE(c.handle_at(3).valid());
  EXPECT_TRUE(c.handle_at(2).valid());
}

TEST(Codec, WholeFrameEncode) {
  const MessageCodec c = build(cal_command());
  std::array<std::uint8_t, 8> out{};
  const std::vector<SignalValue> values = {
      {handle(c, "Command"), 1}, {handle(c, "Method"), 2}, {handle(c, "Revolutions"), 250}};
  EXPECT_EQ(c.encode(values, out).error(), (CodecError{CodecErrc::kOutOfRange, 2}));
  const auto report = c.encode(values, out, {.range = RangePolicy::kClamp});
  ASSERT_TRUE(report.has_value());
  ASSERT_EQ(report->clamped.size(), 1u);
  EXPECT_EQ(out, (std::array<std::uint8_t, 8>{1, 2, 100, 0, 0, 0, 0, 0}));
  // Missing and inactive signals.
  const std::vector<SignalValue> missing = {{handle(c, "Command"), 1}, {handle(c, "Method"), 2}};
  EXPECT_EQ(c.encode(missing, out).error(), (CodecError{CodecErrc::kMissingSignal, 2}));
  EXPECT_TRUE(c.encode(missing, out, {.use_start_values = true}).has_value());
  const std::vector<SignalValue> inactive = {{handle(c, "Command"), 2}, {handle(c, "Method"), 2}};
  EXPECT_EQ(c.encode(inactive, out).error().code, CodecErrc::kInactiveSignal);
  const std::vector<SignalValue> twice = {{handle(c, "Command"), 2}, {handle(c, "Command"), 2}};
  EXPECT_EQ(c.encode(twice, out).error().code, CodecErrc::kDuplicateSignal);
  std::array<std::uint8_t, 4> small{};
  EXPECT_EQ(c.encode(values, small).error().code, CodecErrc::kBufferTooSmall);
}

TEST(Codec, DatabaseLookup) {
  dbc::Database db;
  db.messages.push_back(motohawk());
  db.messages.back().id = 0x1F0;
  dbc::Message bad = make_message(8, {make_signal("Zero", 0, 0)});
  bad.id = 0x10;
  bad.name = "Bad";
  db.messages.push_back(bad);
  dbc::Message ext = cal_command();
  ext.id = 0x1F0;
  ext.extended = true;
  ext.name = "Ext";
  db.messages.push_back(ext);
  const DatabaseCodec codec = DatabaseCodec::build(db);
  ASSERT_EQ(codec.messages().size(), 2u);
  ASSERT_EQ(codec.broken().size(), 1u);
  CanFrame f;
  f.id = 0x1F0;
  EXPECT_EQ(codec.for_frame(f).value()->message().name, "Test");
  f.extended = true;
  EXPECT_EQ(codec.for_frame(f).value()->message().name, "Ext");
  f.id = 0x10;
  f.extended = false;
  EXPECT_EQ(codec.for_frame(f).error().code, CodecErrc::kBrokenMessage);
  f.id = 0x11;
  EXPECT_EQ(codec.for_frame(f).error().code, CodecErrc::kUnknownFrame);
  f.remote = true;
  EXPECT_EQ(codec.for_frame(f).error().code, CodecErrc::kNotADataFrame);
  EXPECT_EQ(codec.find("Ext")->message().id, 0x1F0u);
}

TEST(Codec, ACopiedCodecNamesItsOwnChoices) {
  // The whole-frame decode's choice lookup (short signals: a table by bit pattern) must refer
  // to the copy's own message: a codec copied from one that is gone still names its choices.
  dbc::Signal status = make_signal("Status", 12, 3, ByteOrder::kLittleEndian, false, 1, 0, 0, 4);
  status.choices = {{0, "OK"}, {1, "NOT_CALIBRATED"}, {4, "FAULT"}};
  std::optional<MessageCodec> original(build(make_message(8, {status})));
  const MessageCodec copy = *original;
  original.reset();
  std::array<std::uint8_t, 8> data{};
  data[1] = 0x40;  // Status 4
  DecodedFrame frame;
  ASSERT_TRUE(copy.decode(data, frame, {}));
  ASSERT_EQ(frame.signals.size(), 1u);
  ASSERT_NE(frame.signals[0].choice, nullptr);
  EXPECT_EQ(*frame.signals[0].choice, "FAULT");
  EXPECT_EQ(frame.signals[0].signal, &copy.message().signals[0]);
  data[1] = 0x20;  // Status 2: no VAL_ text
  ASSERT_TRUE(copy.decode(data, frame, {}));
  EXPECT_EQ(frame.signals[0].choice, nullptr);
}

}  // namespace
}  // namespace agw::protocol
