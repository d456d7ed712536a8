// Codec benchmarks, each next to a baseline in the same run:
//  * an 8-signal mixed frame through signal handles (the gateway's hot path) next to the naive
//    bit-by-bit loop (protocol/tests/bit_loop_reference.hpp) doing the same work;
//  * AngleData (dbc/angle_gateway.dbc, 7 Intel signals) and an 11-signal Motorola frame next to
//    the C a DBC code generator emits for exactly that message (cantools' C generator: byte-wise
//    unpack/pack helpers, one decode/encode function per signal, here with rounding on encode):
//    the limit for any codec that reads the layout at run time. Ours three ways: per-signal
//    handles, a whole-frame decode/encode into reusable objects (what dbc-tool uses), and the
//    allocating whole-frame decode. Every fixture checks first that ours and the baseline agree.
//  * E2E protect + check, and reading one candump -L line.
//
//   build/protocol/bench/agw_protocol_codec_bench --benchmark_repetitions=10
//       --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <vector>

#include "protocol/bench/generated_messages.hpp"
#include "protocol/candump.hpp"
#include "protocol/codec.hpp"
#include "protocol/e2e.hpp"
#include "protocol/tests/bit_loop_reference.hpp"
#include "protocol/tests/signal_builder.hpp"

namespace agw::protocol {
namespace {

constexpr auto kIntel = dbc::ByteOrder::kLittleEndian;
constexpr auto kMotorola = dbc::ByteOrder::kBigEndian;
using test::make_signal;

// 8 signals filling 64 bits: Intel and Motorola, signed, scaled, byte-crossing.
dbc::Message bench_message() {
  dbc::Message m;
  m.id = 0x190;
  m.name = "Bench8";
  m.size = 8;
  m.signals = {
      make_signal("A", 0, 8, kIntel, false, 1, 0, 0, 255),
      make_signal("B", 8, 4, kIntel, false, 1, 0, 0, 15),
      make_signal("C", 12, 4, kIntel, false, 1, 0, 0, 15),
      make_signal("D", 16, 16, kIntel, false, 0.01, 0, 0, 655.35),
      make_signal("E", 32, 10, kIntel, true, 0.5, 0, -256, 255.5),
      make_signal("F", 42, 6, kIntel, false, 1, 0, 0, 63),
      make_signal("G", 55, 4, kMotorola, false, 1, 0, 0, 15),
      make_signal("H", 51, 12, kMotorola, true, 0.1, -10, -214.8, 194.7),
  };
  return m;
}

constexpr std::array<double, 8> kValues = {200, 7, 9, 123.45, -100.5, 42, 11, 55.5};

// ---- ours: handles, no allocation ---------------------------------------------------------

struct CodecFixture {
  MessageCodec codec = MessageCodec::build(bench_message()).value();
  std::array<SignalHandle, 8> handles{};
  CodecFixture() {
    for (std::size_t i = 0; i < handles.size(); ++i)
      handles[i] = codec.handle_at(i);
  }
};

void BM_Decode8_Codec(benchmark::State& state) {
  const CodecFixture f;
  std::array<std::uint8_t, 8> frame{};
  for (std::size_t i = 0; i < 8; ++i)
    (void)f.codec.encode_physical(f.handles[i], kValues[i], frame);
  for (auto _ : state) {
    benchmark::DoNotOptimize(frame);
    double sum = 0;
    for (const SignalHandle h : f.handles)
      sum += f.codec.decode_physical(h, frame).value_or(0.0);
    benchmark::DoNotOptimize(sum);
  }
}
BENCHMARK(BM_Decode8_Codec);

void BM_Encode8_Codec(benchmark::State& state) {
  const CodecFixture f;
  std::array<std::uint8_t, 8> frame{};
  std::array<double, 8> values = kValues;
  for (auto _ : state) {
    benchmark::DoNotOptimize(values);
    int ok = 0;
    for (std::size_t i = 0; i < 8; ++i)
      ok += f.codec.encode_physical(f.handles[i], values[i], frame).has_value();
    benchmark::DoNotOptimize(frame);
    benchmark::DoNotOptimize(ok);
  }
}
BENCHMARK(BM_Encode8_Codec);

// ---- the naive reference: a bit at a time -------------------------------------------------

struct Naive {
  std::vector<dbc::Signal> signals = bench_message().signals;
};

void BM_Decode8_BitLoop(benchmark::State& state) {
  const Naive n;
  std::array<std::uint8_t, 8> frame{};
  const CodecFixture f;
  for (std::size_t i = 0; i < 8; ++i)
    (void)f.codec.encode_physical(f.handles[i], kValues[i], frame);
  for (auto _ : state) {
    benchmark::DoNotOptimize(frame);
    double sum = 0;
    for (const dbc::Signal& s : n.signals) {
      std::uint64_t raw = reference::read_bits(frame, s.start_bit, s.length,
                                               s.byte_order == dbc::ByteOrder::kBigEndian);
      if (s.is_signed) raw = reference::sign_extend(raw, s.length);
      const double r = s.is_signed ? static_cast<double>(static_cast<std::int64_t>(raw))
                                   : static_cast<double>(raw);
      sum += r * s.factor + s.offset;
    }
    benchmark::DoNotOptimize(sum);
  }
}
BENCHMARK(BM_Decode8_BitLoop);

void BM_Encode8_BitLoop(benchmark::State& state) {
  const Naive n;
  std::array<std::uint8_t, 8> frame{};
  std::array<double, 8> values = kValues;
  for (auto _ : state) {
    benchmark::DoNotOptimize(values);
    int ok = 0;
    for (std::size_t i = 0; i < 8; ++i) {
      const dbc::Signal& s = n.signals[i];
      if (values[i] < s.minimum || values[i] > s.maximum) continue;  // same range check
      const double raw = std::round((values[i] - s.offset) / s.factor);
      reference::write_bits(frame, s.start_bit, s.length,
                            s.byte_order == dbc::ByteOrder::kBigEndian,
                            static_cast<std::uint64_t>(static_cast<std::int64_t>(raw)));
      ++ok;
    }
    benchmark::DoNotOptimize(frame);
    benchmark::DoNotOptimize(ok);
  }
}
BENCHMARK(BM_Encode8_BitLoop);

// ---- generated-code baselines: AngleData and an 11-signal Motorola frame -----------------------
// generated_messages.hpp: the C a DBC code generator emits for the two messages. `generated::`
// is that code compiled on its own (generated_messages.cpp, as the generator's .c file is);
// `generated::inlined::` is the same code visible to the caller (LTO, or a header-only
// generator): the absolute floor, shown for reference.

dbc::Message angle_data_message() {
  dbc::Message m;
  m.id = 400;
  m.name = "AngleData";
  m.size = 8;
  m.signals = {
      make_signal("Crc", 0, 8, kIntel, false, 1, 0, 0, 255),
      make_signal("AliveCounter", 8, 4, kIntel, false, 1, 0, 0, 14),
      make_signal("Status", 12, 3, kIntel, false, 1, 0, 0, 4),
      make_signal("SecurityDisabled", 15, 1, kIntel, false, 1, 0, 0, 1),
      make_signal("Angle", 16, 16, kIntel, false, 0.01, 0, 0, 359.99),
      make_signal("Turns", 32, 14, kIntel, true, 1, 0, -8191, 8191),
      make_signal("Velocity", 46, 18, kIntel, true, 0.5, 0, -65535, 65535),
  };
  // The VAL_ tables of the DBC: the whole-frame decode looks choices up, the baseline does not.
  m.signals[2].choices = {
      {0, "OK"}, {1, "NOT_CALIBRATED"}, {2, "FAULT"}, {3, "DEGRADED"}, {4, "STALE"}};
  m.signals[3].choices = {{0, "SECURED"}, {1, "DISABLED"}};
  m.signals[4].choices = {{65535, "SNA"}};
  return m;
}
constexpr std::array<double, 7> kAngleValues = {90, 7, 3, 0, 123.45, -3, -90.5};

dbc::Message radar_track_message() {
  dbc::Message m;
  m.id = 1280;
  m.name = "RadarTrack";
  m.size = 8;
  m.signals = {
      make_signal("TrackId", 7, 6, kMotorola, false, 1, 0, 0, 63),
      make_signal("Status", 1, 2, kMotorola, false, 1, 0, 0, 3),
      make_signal("Range", 15, 12, kMotorola, false, 0.05, 0, 0, 204.75),
      make_signal("Angle", 19, 10, kMotorola, true, 0.1, 0, -51.2, 51.1),
      make_signal("RangeRate", 25, 11, kMotorola, true, 0.05, 0, -51.2, 51.15),
      make_signal("Moving", 46, 1, kMotorola, false, 1, 0, 0, 1),
      make_signal("Width", 45, 4, kMotorola, false, 0.25, 0, 0, 3.75),
      make_signal("Quality", 41, 2, kMotorola, false, 1, 0, 0, 3),
      make_signal("Amplitude", 55, 8, kMotorola, true, 0.5, -20, -84, 43.5),
      make_signal("Counter", 63, 4, kMotorola, false, 1, 0, 0, 15),
      make_signal("Crc4", 59, 4, kMotorola, false, 1, 0, 0, 15),
  };
  return m;
}
constexpr std::array<double, 11> kRadarValues = {42,   2, 123.45, -12.3, 7.5, 1,
                                                 2.25, 3, -31.5,  9,     5};

template <std::size_t N>
struct MessageFixture {
  MessageCodec codec;
  std::array<SignalHandle, N> handles{};
  std::array<SignalValue, N> values{};
  std::array<std::uint8_t, 8> frame{};
  MessageFixture(const dbc::Message& m, const std::array<double, N>& physical)
      : codec(MessageCodec::build(m).value()) {
    for (std::size_t i = 0; i < N; ++i) {
      handles[i] = codec.handle_at(i);
      values[i] = {handles[i], physical[i]};
    }
    (void)codec.encode(values, frame);
  }
};

// Decode into a double per signal, as the generated *_decode() functions give them.
template <auto Unpack, auto AngleDecode, auto VelocityDecode>
void angle_data_decode_generated(benchmark::State& state) {
  const MessageFixture<7> f(angle_data_message(), kAngleValues);
  std::array<std::uint8_t, 8> frame = f.frame;
  std::array<double, 7> out{};
  generated::AngleData d{};
  Unpack(&d, frame.data(), frame.size());
  if (AngleDecode(d.angle) != f.codec.decode_physical(f.handles[4], frame) ||
      VelocityDecode(d.velocity) != f.codec.decode_physical(f.handles[6], frame))
    state.SkipWithError("baseline and codec disagree");
  for (auto _ : state) {
    benchmark::DoNotOptimize(frame);
    Unpack(&d, frame.data(), frame.size());
    out[0] = static_cast<double>(d.crc);
    out[1] = static_cast<double>(d.alive_counter);
    out[2] = static_cast<double>(d.status);
    out[3] = static_cast<double>(d.security_disabled);
    out[4] = AngleDecode(d.angle);
    out[5] = static_cast<double>(d.turns);
    out[6] = VelocityDecode(d.velocity);
    benchmark::DoNotOptimize(out);
  }
}

void BM_AngleData_Decode_GeneratedC(benchmark::State& state) {
  angle_data_decode_generated<generated::angle_data_unpack, generated::angle_data_angle_decode,
                              generated::angle_data_velocity_decode>(state);
}
BENCHMARK(BM_AngleData_Decode_GeneratedC);

void BM_AngleData_Decode_GeneratedCInlined(benchmark::State& state) {
  namespace g = generated::inlined;
  angle_data_decode_generated<g::angle_data_unpack, g::angle_data_angle_decode,
                              g::angle_data_velocity_decode>(state);
}
BENCHMARK(BM_AngleData_Decode_GeneratedCInlined);

template <std::size_t N>
void decode_handles(benchmark::State& state, const MessageFixture<N>& f) {
  std::array<std::uint8_t, 8> frame = f.frame;
  std::array<double, N> out{};
  for (auto _ : state) {
    benchmark::DoNotOptimize(frame);
    for (std::size_t i = 0; i < N; ++i)
      out[i] = f.codec.decode_physical(f.handles[i], frame).value_or(0.0);
    benchmark::DoNotOptimize(out);
  }
}

template <std::size_t N>
void decode_values(benchmark::State& state, const MessageFixture<N>& f) {
  std::array<std::uint8_t, 8> frame = f.frame;
  std::array<SignalValue, N> out{};
  for (auto _ : state) {
    benchmark::DoNotOptimize(frame);
    const auto n = f.codec.decode(frame, out);
    benchmark::DoNotOptimize(n);
    benchmark::DoNotOptimize(out);
  }
}

template <std::size_t N>
void decode_whole_frame(benchmark::State& state, const MessageFixture<N>& f) {
  std::array<std::uint8_t, 8> frame = f.frame;
  DecodedFrame decoded;
  decoded.reserve(N);
  for (auto _ : state) {
    benchmark::DoNotOptimize(frame);
    (void)f.codec.decode(frame, decoded);
    benchmark::DoNotOptimize(decoded.signals.data());
    benchmark::ClobberMemory();
  }
}

template <std::size_t N>
void decode_whole_frame_allocating(benchmark::State& state, const MessageFixture<N>& f) {
  std::array<std::uint8_t, 8> frame = f.frame;
  for (auto _ : state) {
    benchmark::DoNotOptimize(frame);
    auto d = f.codec.decode(frame);
    benchmark::DoNotOptimize(d);
  }
}

void BM_AngleData_Decode_Handles(benchmark::State& state) {
  decode_handles(state, MessageFixture<7>(angle_data_message(), kAngleValues));
}
BENCHMARK(BM_AngleData_Decode_Handles);

void BM_AngleData_Decode_Values(benchmark::State& state) {
  decode_values(state, MessageFixture<7>(angle_data_message(), kAngleValues));
}
BENCHMARK(BM_AngleData_Decode_Values);

void BM_AngleData_Decode_WholeFrame(benchmark::State& state) {
  decode_whole_frame(state, MessageFixture<7>(angle_data_message(), kAngleValues));
}
BENCHMARK(BM_AngleData_Decode_WholeFrame);

void BM_AngleData_Decode_WholeFrameAllocating(benchmark::State& state) {
  decode_whole_frame_allocating(state, MessageFixture<7>(angle_data_message(), kAngleValues));
}
BENCHMARK(BM_AngleData_Decode_WholeFrameAllocating);

template <auto Unpack, auto Range, auto Angle, auto RangeRate, auto Width, auto Amplitude>
void radar_track_decode_generated(benchmark::State& state) {
  const MessageFixture<11> f(radar_track_message(), kRadarValues);
  std::array<std::uint8_t, 8> frame = f.frame;
  std::array<double, 11> out{};
  generated::RadarTrack d{};
  Unpack(&d, frame.data(), frame.size());
  if (RangeRate(d.range_rate) != f.codec.decode_physical(f.handles[4], frame) ||
      Amplitude(d.amplitude) != f.codec.decode_physical(f.handles[8], frame))
    state.SkipWithError("baseline and codec disagree");
  for (auto _ : state) {
    benchmark::DoNotOptimize(frame);
    Unpack(&d, frame.data(), frame.size());
    out[0] = static_cast<double>(d.track_id);
    out[1] = static_cast<double>(d.status);
    out[2] = Range(d.range);
    out[3] = Angle(d.angle);
    out[4] = RangeRate(d.range_rate);
    out[5] = static_cast<double>(d.moving);
    out[6] = Width(d.width);
    out[7] = static_cast<double>(d.quality);
    out[8] = Amplitude(d.amplitude);
    out[9] = static_cast<double>(d.counter);
    out[10] = static_cast<double>(d.crc4);
    benchmark::DoNotOptimize(out);
  }
}

void BM_RadarTrack_Decode_GeneratedC(benchmark::State& state) {
  namespace g = generated;
  radar_track_decode_generated<g::radar_track_unpack, g::radar_track_range_decode,
                               g::radar_track_angle_decode, g::radar_track_range_rate_decode,
                               g::radar_track_width_decode, g::radar_track_amplitude_decode>(state);
}
BENCHMARK(BM_RadarTrack_Decode_GeneratedC);

void BM_RadarTrack_Decode_GeneratedCInlined(benchmark::State& state) {
  namespace g = generated::inlined;
  radar_track_decode_generated<g::radar_track_unpack, g::radar_track_range_decode,
                               g::radar_track_angle_decode, g::radar_track_range_rate_decode,
                               g::radar_track_width_decode, g::radar_track_amplitude_decode>(state);
}
BENCHMARK(BM_RadarTrack_Decode_GeneratedCInlined);

void BM_RadarTrack_Decode_Handles(benchmark::State& state) {
  decode_handles(state, MessageFixture<11>(radar_track_message(), kRadarValues));
}
BENCHMARK(BM_RadarTrack_Decode_Handles);

void BM_RadarTrack_Decode_Values(benchmark::State& state) {
  decode_values(state, MessageFixture<11>(radar_track_message(), kRadarValues));
}
BENCHMARK(BM_RadarTrack_Decode_Values);

void BM_RadarTrack_Decode_WholeFrame(benchmark::State& state) {
  decode_whole_frame(state, MessageFixture<11>(radar_track_message(), kRadarValues));
}
BENCHMARK(BM_RadarTrack_Decode_WholeFrame);

// Encode: physical doubles in, 8 bytes out; the baselines round half away from zero.
template <auto U8, auto AngleEncode, auto TurnsEncode, auto VelocityEncode, auto Pack>
void angle_data_encode_generated(benchmark::State& state) {
  const MessageFixture<7> f(angle_data_message(), kAngleValues);
  std::array<double, 7> v = kAngleValues;
  std::array<std::uint8_t, 8> frame{};
  for (auto _ : state) {
    benchmark::DoNotOptimize(v);
    generated::AngleData d{};
    d.crc = U8(v[0]);
    d.alive_counter = U8(v[1]);
    d.status = U8(v[2]);
    d.security_disabled = U8(v[3]);
    d.angle = AngleEncode(v[4]);
    d.turns = TurnsEncode(v[5]);
    d.velocity = VelocityEncode(v[6]);
    Pack(frame.data(), &d, frame.size());
    benchmark::DoNotOptimize(frame);
  }
  if (frame != f.frame) state.SkipWithError("baseline and codec disagree");
}

void BM_AngleData_Encode_GeneratedC(benchmark::State& state) {
  namespace g = generated;
  angle_data_encode_generated<g::angle_data_u8_encode, g::angle_data_angle_encode,
                              g::angle_data_turns_encode, g::angle_data_velocity_encode,
                              g::angle_data_pack>(state);
}
BENCHMARK(BM_AngleData_Encode_GeneratedC);

void BM_AngleData_Encode_GeneratedCInlined(benchmark::State& state) {
  namespace g = generated::inlined;
  angle_data_encode_generated<g::angle_data_u8_encode, g::angle_data_angle_encode,
                              g::angle_data_turns_encode, g::angle_data_velocity_encode,
                              g::angle_data_pack>(state);
}
BENCHMARK(BM_AngleData_Encode_GeneratedCInlined);

// With the generator's *_is_in_range() checks (our encode checks the range too).
void BM_AngleData_Encode_GeneratedCRangeChecked(benchmark::State& state) {
  namespace g = generated;
  std::array<double, 7> v = kAngleValues;
  std::array<std::uint8_t, 8> frame{};
  for (auto _ : state) {
    benchmark::DoNotOptimize(v);
    generated::AngleData d{};
    d.crc = g::angle_data_u8_encode(v[0]);
    d.alive_counter = g::angle_data_u8_encode(v[1]);
    d.status = g::angle_data_u8_encode(v[2]);
    d.security_disabled = g::angle_data_u8_encode(v[3]);
    d.angle = g::angle_data_angle_encode(v[4]);
    d.turns = g::angle_data_turns_encode(v[5]);
    d.velocity = g::angle_data_velocity_encode(v[6]);
    const bool ok = g::angle_data_alive_counter_is_in_range(d.alive_counter) &&
                    g::angle_data_status_is_in_range(d.status) &&
                    g::angle_data_security_disabled_is_in_range(d.security_disabled) &&
                    g::angle_data_angle_is_in_range(d.angle) &&
                    g::angle_data_turns_is_in_range(d.turns) &&
                    g::angle_data_velocity_is_in_range(d.velocity);
    if (ok) g::angle_data_pack(frame.data(), &d, frame.size());
    benchmark::DoNotOptimize(frame);
  }
}
BENCHMARK(BM_AngleData_Encode_GeneratedCRangeChecked);

template <std::size_t N>
void encode_handles(benchmark::State& state, const MessageFixture<N>& f,
                    const std::array<double, N>& physical) {
  std::array<double, N> v = physical;
  std::array<std::uint8_t, 8> frame{};
  for (auto _ : state) {
    benchmark::DoNotOptimize(v);
    int ok = 0;
    for (std::size_t i = 0; i < N; ++i)
      ok += f.codec.encode_physical(f.handles[i], v[i], frame).has_value();
    benchmark::DoNotOptimize(frame);
    benchmark::DoNotOptimize(ok);
  }
  if (frame != f.frame) state.SkipWithError("handle encode differs from the whole-frame one");
}

template <std::size_t N>
void encode_whole_frame(benchmark::State& state, const MessageFixture<N>& f) {
  std::array<SignalValue, N> values = f.values;
  std::array<std::uint8_t, 8> frame{};
  EncodeReport report;
  report.reserve(N);
  for (auto _ : state) {
    benchmark::DoNotOptimize(values);
    const bool ok = f.codec.encode(values, frame, report).has_value();
    benchmark::DoNotOptimize(frame);
    benchmark::DoNotOptimize(ok);
  }
  if (frame != f.frame) state.SkipWithError("whole-frame encode differs");
}

void BM_AngleData_Encode_Handles(benchmark::State& state) {
  encode_handles(state, MessageFixture<7>(angle_data_message(), kAngleValues), kAngleValues);
}
BENCHMARK(BM_AngleData_Encode_Handles);

void BM_AngleData_Encode_WholeFrame(benchmark::State& state) {
  encode_whole_frame(state, MessageFixture<7>(angle_data_message(), kAngleValues));
}
BENCHMARK(BM_AngleData_Encode_WholeFrame);

template <auto U8, auto Range, auto Angle, auto RangeRate, auto Width, auto Amplitude, auto Pack>
void radar_track_encode_generated(benchmark::State& state) {
  const MessageFixture<11> f(radar_track_message(), kRadarValues);
  std::array<double, 11> v = kRadarValues;
  std::array<std::uint8_t, 8> frame{};
  for (auto _ : state) {
    benchmark::DoNotOptimize(v);
    generated::RadarTrack d{};
    d.track_id = U8(v[0]);
    d.status = U8(v[1]);
    d.range = Range(v[2]);
    d.angle = Angle(v[3]);
    d.range_rate = RangeRate(v[4]);
    d.moving = U8(v[5]);
    d.width = Width(v[6]);
    d.quality = U8(v[7]);
    d.amplitude = Amplitude(v[8]);
    d.counter = U8(v[9]);
    d.crc4 = U8(v[10]);
    Pack(frame.data(), &d, frame.size());
    benchmark::DoNotOptimize(frame);
  }
  if (frame != f.frame) state.SkipWithError("baseline and codec disagree");
}

void BM_RadarTrack_Encode_GeneratedC(benchmark::State& state) {
  namespace g = generated;
  radar_track_encode_generated<g::radar_track_u8_encode, g::radar_track_range_encode,
                               g::radar_track_angle_encode, g::radar_track_range_rate_encode,
                               g::radar_track_width_encode, g::radar_track_amplitude_encode,
                               g::radar_track_pack>(state);
}
BENCHMARK(BM_RadarTrack_Encode_GeneratedC);

void BM_RadarTrack_Encode_GeneratedCInlined(benchmark::State& state) {
  namespace g = generated::inlined;
  radar_track_encode_generated<g::radar_track_u8_encode, g::radar_track_range_encode,
                               g::radar_track_angle_encode, g::radar_track_range_rate_encode,
                               g::radar_track_width_encode, g::radar_track_amplitude_encode,
                               g::radar_track_pack>(state);
}
BENCHMARK(BM_RadarTrack_Encode_GeneratedCInlined);

// With the generator's *_is_in_range() checks: the like-for-like baseline of our encode, which
// rounds and checks every value against its range.
void BM_RadarTrack_Encode_GeneratedCRangeChecked(benchmark::State& state) {
  namespace g = generated;
  const MessageFixture<11> f(radar_track_message(), kRadarValues);
  std::array<double, 11> v = kRadarValues;
  std::array<std::uint8_t, 8> frame{};
  for (auto _ : state) {
    benchmark::DoNotOptimize(v);
    generated::RadarTrack d{};
    d.track_id = g::radar_track_u8_encode(v[0]);
    d.status = g::radar_track_u8_encode(v[1]);
    d.range = g::radar_track_range_encode(v[2]);
    d.angle = g::radar_track_angle_encode(v[3]);
    d.range_rate = g::radar_track_range_rate_encode(v[4]);
    d.moving = g::radar_track_u8_encode(v[5]);
    d.width = g::radar_track_width_encode(v[6]);
    d.quality = g::radar_track_u8_encode(v[7]);
    d.amplitude = g::radar_track_amplitude_encode(v[8]);
    d.counter = g::radar_track_u8_encode(v[9]);
    d.crc4 = g::radar_track_u8_encode(v[10]);
    const bool ok =
        g::radar_track_u8_is_in_range(d.track_id, 63) &&
        g::radar_track_u8_is_in_range(d.status, 3) && g::radar_track_range_is_in_range(d.range) &&
        g::radar_track_angle_is_in_range(d.angle) &&
        g::radar_track_range_rate_is_in_range(d.range_rate) &&
        g::radar_track_u8_is_in_range(d.moving, 1) && g::radar_track_u8_is_in_range(d.width, 15) &&
        g::radar_track_u8_is_in_range(d.quality, 3) &&
        g::radar_track_amplitude_is_in_range(d.amplitude) &&
        g::radar_track_u8_is_in_range(d.counter, 15) && g::radar_track_u8_is_in_range(d.crc4, 15);
    if (ok) g::radar_track_pack(frame.data(), &d, frame.size());
    benchmark::DoNotOptimize(frame);
  }
  if (frame != f.frame) state.SkipWithError("baseline and codec disagree");
}
BENCHMARK(BM_RadarTrack_Encode_GeneratedCRangeChecked);

void BM_RadarTrack_Encode_Handles(benchmark::State& state) {
  encode_handles(state, MessageFixture<11>(radar_track_message(), kRadarValues), kRadarValues);
}
BENCHMARK(BM_RadarTrack_Encode_Handles);

void BM_RadarTrack_Encode_WholeFrame(benchmark::State& state) {
  encode_whole_frame(state, MessageFixture<11>(radar_track_message(), kRadarValues));
}
BENCHMARK(BM_RadarTrack_Encode_WholeFrame);

// ---- context -------------------------------------------------------------------------------

void BM_DecodeWholeFrame_Allocating(benchmark::State& state) {
  const CodecFixture f;
  std::array<std::uint8_t, 8> frame{};
  for (std::size_t i = 0; i < 8; ++i)
    (void)f.codec.encode_physical(f.handles[i], kValues[i], frame);
  for (auto _ : state) {
    auto d = f.codec.decode(frame);
    benchmark::DoNotOptimize(d);
  }
}
BENCHMARK(BM_DecodeWholeFrame_Allocating);

void BM_E2E_ProtectAndCheck(benchmark::State& state) {
  const E2EConfig cfg{.data_id = 2576};
  E2EProtector tx(cfg);
  E2EChecker rx(cfg);
  std::array<std::uint8_t, 8> frame = {0, 0, 1, 2, 3, 4, 5, 6};
  for (auto _ : state) {
    (void)tx.protect(frame);
    benchmark::DoNotOptimize(rx.check(frame));
  }
}
BENCHMARK(BM_E2E_ProtectAndCheck);

void BM_CandumpParseLogLine(benchmark::State& state) {
  const std::string line = "(1699999999.123456) vcan0 190#5AB13930FDFFD2FF";
  for (auto _ : state) {
    auto r = parse_candump_line(line);
    benchmark::DoNotOptimize(r);
  }
}
BENCHMARK(BM_CandumpParseLogLine);

}  // namespace
}  // namespace agw::protocol

BENCHMARK_MAIN();
