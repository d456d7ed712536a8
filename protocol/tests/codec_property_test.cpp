// Property tests: random layouts — Intel/Motorola, 1..64 bits, signed,
// float32/float64, every CAN FD length — encode → decode is the identity, and the codec agrees
// bit for bit with the naive bit-loop reference (bit_loop_reference.hpp) on random payloads.
// Seeded: a failure prints the seed and the case, so it can be replayed.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "protocol/codec.hpp"
#include "protocol/tests/bit_loop_reference.hpp"

namespace agw::protocol {
namespace {

constexpr std::uint64_t kSeed = 0xA9E7'2026'0003ull;
constexpr int kSingleSignalCases = 20000;
constexpr int kMultiSignalCases = 3000;
constexpr std::array<std::uint32_t, 15> kFdLengths = {1,  2,  3,  4,  5,  6,  7, 8,
                                                      12, 16, 20, 24, 32, 48, 64};

struct Layout {
  dbc::Signal signal;
  std::uint32_t size = 0;
};

std::string describe(const dbc::Signal& s, std::uint32_t size) {
  return "start " + std::to_string(s.start_bit) + " len " + std::to_string(s.length) +
         (s.byte_order == dbc::ByteOrder::kBigEndian ? " @0" : " @1") + (s.is_signed ? "-" : "+") +
         " type " + std::to_string(int(s.value_type)) + " size " + std::to_string(size);
}

// A random signal that fits a frame of `size` bytes.
dbc::Signal random_signal(std::mt19937_64& rng, std::uint32_t size, std::string name) {
  dbc::Signal s;
  s.name = std::move(name);
  const std::uint32_t bits = 8 * size;
  const int kind = static_cast<int>(rng() % 10);
  if (kind == 0 && bits >= 32) {
    s.value_type = dbc::ValueType::kFloat32;
    s.length = 32;
  } else if (kind == 1 && bits >= 64) {
    s.value_type = dbc::ValueType::kFloat64;
    s.length = 64;
  } else {
    s.length = 1 + static_cast<std::uint32_t>(rng() % std::min<std::uint32_t>(64, bits));
    s.is_signed = rng() % 2 == 0;
  }
  s.byte_order = rng() % 2 ? dbc::ByteOrder::kBigEndian : dbc::ByteOrder::kLittleEndian;
  const std::uint32_t first = static_cast<std::uint32_t>(rng() % (bits - s.length + 1));
  // Intel: `first` is the start bit. Motorola: `first` is the network position of the MSB.
  s.start_bit =
      s.byte_order == dbc::ByteOrder::kLittleEndian ? first : 8 * (first / 8) + 7 - first % 8;
  return s;
}

std::uint64_t random_raw(std::mt19937_64& rng, const dbc::Signal& s) {
  const std::uint64_t mask = s.length == 64 ? ~0ull : (1ull << s.length) - 1;
  const std::uint64_t bits = rng() & mask;
  return s.is_signed ? reference::sign_extend(bits, s.length) : bits;
}

MessageCodec build_single(const dbc::Signal& s, std::uint32_t size) {
  dbc::Message m;
  m.name = "Random";
  m.size = size;
  m.signals = {s};
  auto c = MessageCodec::build(m);
  EXPECT_TRUE(c.has_value()) << describe(s, size);
  return std::move(*c);
}

TEST(CodecProperty, RandomLayoutsAgreeWithBitLoopAndRoundTrip) {
  std::mt19937_64 rng(kSeed);
  for (int n = 0; n < kSingleSignalCases; ++n) {
    const std::uint32_t size = kFdLengths[rng() % kFdLengths.size()];
    const dbc::Signal s = random_signal(rng, size, "S");
    const bool be = s.byte_order == dbc::ByteOrder::kBigEndian;
    const std::string where =
        "seed " + std::to_string(kSeed) + " case " + std::to_string(n) + ": " + describe(s, size);
    const MessageCodec c = build_single(s, size);
    const SignalHandle h = c.handle_at(0);

    // Heap buffers of exactly the frame size, so that ASan sees any over-read.
    std::vector<std::uint8_t> payload(size);
    for (auto& b : payload)
      b = static_cast<std::uint8_t>(rng());

    // Decode agrees with the reference on random data.
    std::uint64_t expected = reference::read_bits(payload, s.start_bit, s.length, be);
    if (s.is_signed) expected = reference::sign_extend(expected, s.length);
    ASSERT_EQ(c.decode_raw(h, payload).value(), expected) << where;

    // Encode writes exactly the reference's bits and nothing else; decode gives the value back.
    const std::uint64_t raw = random_raw(rng, s);
    std::vector<std::uint8_t> ours = payload;
    std::vector<std::uint8_t> theirs = payload;
    ASSERT_EQ(c.encode_raw(h, raw, ours).value(), EncodeStatus::kExact) << where;
    reference::write_bits(theirs, s.start_bit, s.length, be, raw);
    ASSERT_EQ(ours, theirs) << where;
    ASSERT_EQ(c.decode_raw(h, ours).value(), raw) << where;

    // Physical round trip through the scaling.
    if (s.value_type == dbc::ValueType::kInteger) {
      // Factors and offsets of real DBCs; raw values within 2^50 so that raw·factor + offset
      // is exact enough in double for the rounding to land on the same raw value.
      static constexpr double kFactors[] = {1.0, 0.5, 0.01, -0.25, 3.0, 0.03125};
      static constexpr double kOffsets[] = {0.0, -40.0, 100.5, -273.0};
      dbc::Signal scaled = s;
      scaled.factor = kFactors[rng() % std::size(kFactors)];
      scaled.offset = kOffsets[rng() % std::size(kOffsets)];
      const MessageCodec cs = build_single(scaled, size);
      std::uint64_t r = random_raw(rng, s);
      if (s.length > 50)
        r = s.is_signed ? reference::sign_extend(r & ((1ull << 50) - 1), 50)
                        : r & ((1ull << 50) - 1);
      const double phys = cs.to_physical(h, r);
      std::vector<std::uint8_t> buf(size);
      ASSERT_EQ(cs.encode_physical(h, phys, buf).value(), EncodeStatus::kExact) << where;
      ASSERT_EQ(cs.decode_raw(h, buf).value(), r) << where << " phys " << phys;
      ASSERT_EQ(cs.decode_physical(h, buf).value(), phys) << where;
    } else {
      double value = 0.0;
      if (s.value_type == dbc::ValueType::kFloat32) {
        float f = std::bit_cast<float>(static_cast<std::uint32_t>(rng()));
        if (!std::isfinite(f)) f = 1.5f;
        value = f;
      } else {
        value = std::bit_cast<double>(rng());
        if (!std::isfinite(value)) value = -2.25;
      }
      std::vector<std::uint8_t> buf(size);
      ASSERT_TRUE(c.encode_physical(h, value, buf).has_value()) << where;
      ASSERT_EQ(c.decode_physical(h, buf).value(), value) << where;
    }

    // Any shorter payload that cuts the signal is reported, never over-read.
    const std::uint32_t end = reference::end_byte(s.start_bit, s.length, be);
    const std::uint32_t cut = static_cast<std::uint32_t>(rng() % end);
    const std::vector<std::uint8_t> short_payload(payload.begin(), payload.begin() + cut);
    ASSERT_EQ(c.decode_raw(h, short_payload).error().code, CodecErrc::kSignalOutsidePayload)
        << where;
    // …and a payload that just holds it is enough.
    const std::vector<std::uint8_t> exact(payload.begin(), payload.begin() + end);
    ASSERT_EQ(c.decode_raw(h, exact).value(), c.decode_raw(h, payload).value()) << where;
  }
}

TEST(CodecProperty, RandomMultiSignalFramesRoundTrip) {
  std::mt19937_64 rng(kSeed + 1);
  for (int n = 0; n < kMultiSignalCases; ++n) {
    const std::uint32_t size = kFdLengths[rng() % kFdLengths.size()];
    dbc::Message m;
    m.name = "Random";
    m.size = size;
    std::array<std::uint64_t, 8> used{};
    const int wanted = 1 + static_cast<int>(rng() % 8);
    for (int k = 0, tries = 0; k < wanted && tries < 50; ++tries) {
      dbc::Signal s = random_signal(rng, size, "S" + std::to_string(k));
      // Keep signals disjoint (where signals share bits, an encode overwrites the earlier one).
      std::vector<std::uint8_t> probe(size);
      reference::write_bits(probe, s.start_bit, s.length,
                            s.byte_order == dbc::ByteOrder::kBigEndian, ~0ull);
      std::array<std::uint64_t, 8> bits{};
      for (std::uint32_t i = 0; i < 8 * size; ++i)
        if ((probe[i / 8] >> (i % 8)) & 1) bits[i / 64] |= 1ull << (i % 64);
      bool clash = false;
      for (int w = 0; w < 8; ++w)
        clash = clash || (bits[w] & used[w]);
      if (clash) continue;
      for (int w = 0; w < 8; ++w)
        used[w] |= bits[w];
      m.signals.push_back(s);
      ++k;
    }
    const auto codec = MessageCodec::build(m);
    ASSERT_TRUE(codec.has_value());
    std::vector<std::uint64_t> raws;
    std::vector<SignalValue> values;
    for (std::size_t k = 0; k < m.signals.size(); ++k) {
      std::uint64_t r = random_raw(rng, m.signals[k]);
      if (m.signals[k].value_type != dbc::ValueType::kInteger) {
        // Finite floats only: NaN payloads are not unique (and NaN != NaN).
        const double v =
            m.signals[k].value_type == dbc::ValueType::kFloat32
                ? static_cast<double>(static_cast<float>(static_cast<std::int32_t>(r % 100000)) /
                                      8.0f)
                : static_cast<double>(static_cast<std::int64_t>(r % 1000000007)) / 1024.0;
        r = m.signals[k].value_type == dbc::ValueType::kFloat32
                ? std::bit_cast<std::uint32_t>(static_cast<float>(v))
                : std::bit_cast<std::uint64_t>(v);
      } else if (m.signals[k].length > 53) {
        r &= (1ull << 53) - 1;  // physical values are doubles: keep integers exact
      }
      raws.push_back(r);
      values.push_back({codec->handle_at(k), codec->to_physical(codec->handle_at(k), r)});
    }
    std::vector<std::uint8_t> frame(size);
    ASSERT_TRUE(codec->encode(values, frame).has_value()) << "case " << n;
    const auto decoded = codec->decode(frame);
    ASSERT_TRUE(decoded.has_value()) << "case " << n << ": " << codec->describe(decoded.error());
    ASSERT_EQ(decoded->signals.size(), m.signals.size());
    for (std::size_t k = 0; k < m.signals.size(); ++k)
      ASSERT_EQ(decoded->signals[k].raw, raws[k])
          << "case " << n << " signal " << k << " " << describe(m.signals[k], size);
  }
}

// A random message of up to 12 signals that may share bits; with `mux`, signal 0 is an 8-bit
// switch and some others are switched by values 0..3 of it.
dbc::Message random_message(std::mt19937_64& rng, std::uint32_t size, bool mux) {
  dbc::Message m;
  m.name = "Random";
  m.size = size;
  const int count = 1 + static_cast<int>(rng() % 12);
  for (int k = 0; k < count; ++k) {
    dbc::Signal s = random_signal(rng, size, "S" + std::to_string(k));
    s.factor = rng() % 2 ? 1.0 : 0.25;
    s.offset = rng() % 3 == 0 ? -10.0 : 0.0;
    if (s.value_type != dbc::ValueType::kInteger) s.factor = 1.0, s.offset = 0.0;
    if (rng() % 4 == 0) s.choices = {{0, "ZERO"}, {1, "ONE"}, {3, "THREE"}};
    if (mux && k == 0) {
      s = random_signal(rng, size, "S0");
      s.value_type = dbc::ValueType::kInteger;
      s.length = 2;
      s.is_signed = false;
      s.mux_role = dbc::MuxRole::kMultiplexor;
    } else if (mux && rng() % 2) {
      s.mux_role = dbc::MuxRole::kMultiplexed;
      s.mux_value = rng() % 4;
    }
    m.signals.push_back(s);
  }
  return m;
}

TEST(CodecProperty, WholeFrameDecodeAgreesWithTheHandlePath) {
  // One reusable frame for every case, through the one-load path and the general path alike
  // (payloads shorter and longer than the message, multiplexed and overlapping signals).
  std::mt19937_64 rng(kSeed + 2);
  DecodedFrame frame;
  for (int n = 0; n < kMultiSignalCases; ++n) {
    const std::uint32_t size = kFdLengths[rng() % kFdLengths.size()];
    const dbc::Message m = random_message(rng, size, rng() % 3 == 0);
    const auto codec = MessageCodec::build(m);
    ASSERT_TRUE(codec.has_value()) << "case " << n << ": " << to_string(codec.error().code);
    const std::uint32_t length = rng() % 4 == 0 ? static_cast<std::uint32_t>(rng() % 65) : size;
    std::vector<std::uint8_t> payload(length);
    for (auto& b : payload)
      b = static_cast<std::uint8_t>(rng());
    const std::string where = "case " + std::to_string(n) + " size " + std::to_string(size) +
                              " payload " + std::to_string(length);
    ASSERT_TRUE(codec->decode(payload, frame, {.allow_truncated = true}).has_value()) << where;
    EXPECT_EQ(frame.length_mismatch, length != size) << where;
    std::size_t next = 0;
    std::size_t next_truncated = 0;
    for (std::size_t i = 0; i < codec->signal_count(); ++i) {
      const SignalHandle h = codec->handle_at(i);
      const dbc::Signal& s = codec->signal(h);
      // Active: every switch up the chain is in the payload and selects it.
      const bool active = codec->is_active(h, payload).value_or(false);
      const bool beyond = reference::end_byte(s.start_bit, s.length,
                                              s.byte_order == dbc::ByteOrder::kBigEndian) > length;
      if (active && beyond) {
        ASSERT_LT(next_truncated, frame.truncated.size()) << where << " signal " << i;
        ASSERT_EQ(frame.truncated[next_truncated++], h) << where;
        ASSERT_EQ(codec->decode_raw(h, payload).error().code, CodecErrc::kSignalOutsidePayload);
      } else if (active) {
        const auto raw = codec->decode_raw(h, payload);
        ASSERT_TRUE(raw.has_value()) << where << " signal " << i;
        ASSERT_LT(next, frame.signals.size()) << where << " signal " << i;
        const DecodedSignal& d = frame.signals[next++];
        ASSERT_EQ(d.handle, h) << where;
        ASSERT_EQ(d.raw, *raw) << where << " signal " << i;
        const double physical = codec->decode_physical(h, payload).value();
        if (std::isnan(physical))
          ASSERT_TRUE(std::isnan(d.physical)) << where;
        else
          ASSERT_EQ(d.physical, physical) << where << " signal " << i;
        ASSERT_EQ(d.choice, codec->choice_text(h, *raw)) << where;
      } else {
        ASSERT_FALSE(codec->decode_raw(h, payload).has_value()) << where << " signal " << i;
      }
    }
    // A switch value that selects no signal is reported, once per decoded switch.
    std::size_t unused = 0;
    for (const DecodedSignal& d : frame.signals) {
      if (d.signal->mux_role != dbc::MuxRole::kMultiplexor) continue;
      bool selects = false;
      for (const dbc::Signal& other : m.signals)
        selects =
            selects || (other.mux_role == dbc::MuxRole::kMultiplexed && other.mux_value == d.raw);
      if (selects) continue;
      ASSERT_LT(unused, frame.unused_mux_values.size()) << where;
      EXPECT_EQ(frame.unused_mux_values[unused].switch_signal, d.handle) << where;
      EXPECT_EQ(frame.unused_mux_values[unused++].value, static_cast<std::int64_t>(d.raw));
    }
    EXPECT_EQ(unused, frame.unused_mux_values.size()) << where;
    EXPECT_EQ(next, frame.signals.size()) << where;
    EXPECT_EQ(next_truncated, frame.truncated.size()) << where;
    // Without allow_truncated a frame that cuts an active signal is refused.
    const auto strict = codec->decode(payload);
    EXPECT_EQ(strict.has_value(), frame.truncated.empty()) << where;
  }
}

TEST(CodecProperty, WholeFrameEncodeAgreesWithSignalBySignalEncode) {
  // Signals in DBC order onto a zeroed frame, however the whole-frame encode goes about it (one
  // store for disjoint classic frames); overlaps included, so the order is checked too.
  std::mt19937_64 rng(kSeed + 3);
  EncodeReport report;
  for (int n = 0; n < kMultiSignalCases; ++n) {
    const std::uint32_t size = kFdLengths[rng() % kFdLengths.size()];
    const dbc::Message m = random_message(rng, size, false);
    const auto codec = MessageCodec::build(m);
    ASSERT_TRUE(codec.has_value());
    std::vector<SignalValue> values;
    for (std::size_t i = 0; i < codec->signal_count(); ++i) {
      const SignalHandle h = codec->handle_at(i);
      values.push_back({h, codec->to_physical(h, random_raw(rng, m.signals[i]))});
    }
    const RangePolicy policy = rng() % 2 ? RangePolicy::kClamp : RangePolicy::kStrict;
    std::vector<std::uint8_t> expected(size);
    bool ok = true;
    std::size_t clamped = 0;
    for (const SignalValue& v : values) {
      const auto st = codec->encode_physical(v.handle, v.physical, expected, policy);
      ok = ok && st.has_value();
      clamped += st && *st == EncodeStatus::kClamped;
    }
    std::vector<SignalValue> shuffled = values;
    std::shuffle(shuffled.begin(), shuffled.end(), rng);
    std::vector<std::uint8_t> out(size, 0xA5);
    const auto r = codec->encode(shuffled, out, report, {.range = policy});
    ASSERT_EQ(r.has_value(), ok) << "case " << n;
    if (!ok) continue;
    ASSERT_EQ(out, expected) << "case " << n;
    ASSERT_EQ(report.clamped.size(), clamped) << "case " << n;
  }
}

}  // namespace
}  // namespace agw::protocol
