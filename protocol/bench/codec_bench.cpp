// Codec benchmarks (issue 3, acceptance 7): decode and encode of an 8-signal classic frame
// through signal handles (the gateway's hot path), next to the naive bit-by-bit loop
// (protocol/tests/bit_loop_reference.hpp) doing the same work: same signals, same scaling,
// same range check. Target ≤ 50 ns per frame for each. Also: whole-frame decode (tools),
// E2E protect + check, and reading one candump -L line.
//
//   build/protocol/bench/agw_protocol_codec_bench --benchmark_repetitions=10
//       --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <vector>

#include "protocol/candump.hpp"
#include "protocol/codec.hpp"
#include "protocol/e2e.hpp"
#include "protocol/tests/bit_loop_reference.hpp"

namespace agw::protocol {
namespace {

dbc::Signal sig(const char* name, std::uint32_t start, std::uint32_t length, bool motorola,
                bool is_signed, double factor, double offset, double min, double max) {
  dbc::Signal s;
  s.name = name;
  s.start_bit = start;
  s.length = length;
  s.byte_order = motorola ? dbc::ByteOrder::kBigEndian : dbc::ByteOrder::kLittleEndian;
  s.is_signed = is_signed;
  s.factor = factor;
  s.offset = offset;
  s.minimum = min;
  s.maximum = max;
  return s;
}

// 8 signals filling 64 bits: Intel and Motorola, signed, scaled, byte-crossing.
dbc::Message bench_message() {
  dbc::Message m;
  m.id = 0x190;
  m.name = "Bench8";
  m.size = 8;
  m.signals = {
      sig("A", 0, 8, false, false, 1, 0, 0, 255),
      sig("B", 8, 4, false, false, 1, 0, 0, 15),
      sig("C", 12, 4, false, false, 1, 0, 0, 15),
      sig("D", 16, 16, false, false, 0.01, 0, 0, 655.35),
      sig("E", 32, 10, false, true, 0.5, 0, -256, 255.5),
      sig("F", 42, 6, false, false, 1, 0, 0, 63),
      sig("G", 55, 4, true, false, 1, 0, 0, 15),
      sig("H", 51, 12, true, true, 0.1, -10, -214.8, 194.7),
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
