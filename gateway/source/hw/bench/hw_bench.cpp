// Per-sample cost of the hw source, each against a naive baseline in the same run:
//  - decoding a block of scan records with types parsed once at start vs parsing the *_type
//    text for every value (what a straightforward per-record decoder does);
//  - HwSource::read() end to end (FIFO read, decode, edge merge, TURNS, mapping) for a block of
//    64 records with Q edges and a TURNS PWM, vs the same FIFO read with the naive decoder.
#include <benchmark/benchmark.h>
#include <unistd.h>

#include <array>
#include <cstring>
#include <string>
#include <vector>

#include "gateway/source/hw/hw_source.hpp"
#include "gateway/source/hw/scan_format.hpp"
#include "gateway/source/hw/tests/hw_rig.hpp"

namespace agw::gateway::source::hw::test {
namespace {

constexpr std::size_t kRecords = 64;
const std::array<const char*, 5> kTypes = {"le:s12/16>>4", "be:u16/16>>0", "be:s14/16>>2",
                                           "le:u10/16>>0", "le:s64/64>>0"};
constexpr std::array<std::size_t, 5> kOffsets = {0, 2, 4, 6, 8};
constexpr std::array<double, 4> kScales = {kScale0, kScaleShared, kScale2, kScale3};

std::vector<std::byte> block() {
  std::vector<std::byte> b;
  for (std::size_t i = 0; i < kRecords; ++i) {
    const auto r =
        Rig::record({static_cast<std::int64_t>(i), 7, -3, 100}, static_cast<std::int64_t>(i) * kMs);
    for (auto x : r)
      b.push_back(static_cast<std::byte>(x));
  }
  return b;
}

void BM_DecodeParsedOnce(benchmark::State& st) {
  const auto b = block();
  std::array<ScanType, 5> types{};
  for (std::size_t i = 0; i < 5; ++i)
    types[i] = *parse_scan_type(kTypes[i]);
  for (auto _ : st) {
    double sum = 0;
    for (std::size_t r = 0; r < kRecords; ++r) {
      const std::byte* p = b.data() + r * 16;
      for (std::size_t c = 0; c < 4; ++c) {
        sum += static_cast<double>(decode_scan_value(types[c], p + kOffsets[c])) * kScales[c];
      }
      sum += static_cast<double>(decode_scan_value(types[4], p + kOffsets[4]));
    }
    benchmark::DoNotOptimize(sum);
  }
  st.SetItemsProcessed(static_cast<std::int64_t>(st.iterations() * kRecords));
}
BENCHMARK(BM_DecodeParsedOnce);

void BM_DecodeNaiveParsePerValue(benchmark::State& st) {
  const auto b = block();
  const std::array<std::string, 5> text = {kTypes[0], kTypes[1], kTypes[2], kTypes[3], kTypes[4]};
  for (auto _ : st) {
    double sum = 0;
    for (std::size_t r = 0; r < kRecords; ++r) {
      const std::byte* p = b.data() + r * 16;
      for (std::size_t c = 0; c < 5; ++c) {
        const auto t = parse_scan_type(text[c]);
        const double v = static_cast<double>(decode_scan_value(*t, p + kOffsets[c]));
        sum += c < 4 ? v * kScales[c] : v;
      }
    }
    benchmark::DoNotOptimize(sum);
  }
  st.SetItemsProcessed(static_cast<std::int64_t>(st.iterations() * kRecords));
}
BENCHMARK(BM_DecodeNaiveParsePerValue);

// One FIFO block per iteration; pushing it is excluded from the timing.
void BM_HwSourceReadBlock(benchmark::State& st) {
  Rig rig;
  rig.cfg.turns.enabled = true;
  rig.cfg.turns.line.offset = kTurnsLine;
  HwSource src(rig.cfg, fake_opener(rig.gpio));
  if (const auto started = src.start(); !started) {
    st.SkipWithError(started.error().message.c_str());
    return;
  }
  std::vector<calib::Sample> out(kRecords);
  std::int64_t t0 = 100'000'000'000;
  const TurnsPwmConfig pwm;
  for (auto _ : st) {
    st.PauseTiming();
    std::vector<std::uint8_t> bytes;
    for (std::size_t k = 0; k < kRecords; ++k) {
      const auto r = Rig::record({1, 2, 3, 4}, t0 + static_cast<std::int64_t>(k) * kMs);
      bytes.insert(bytes.end(), r.begin(), r.end());
    }
    rig.tree.push(bytes);
    for (std::int64_t t = t0; t < t0 + 64 * kMs; t += 400'000) {
      rig.gpio.edge(kTurnsLine, t, true);
      rig.gpio.edge(kTurnsLine, t + static_cast<std::int64_t>(pwm.duty_at_zero * 400'000), false);
    }
    rig.gpio.edge(kQ0Line, t0 + 10 * kMs, (t0 / kMs) % 2 == 0);
    t0 += 64 * kMs;
    st.ResumeTiming();
    auto n = src.read(out, t0);
    benchmark::DoNotOptimize(n);
  }
  st.SetItemsProcessed(static_cast<std::int64_t>(st.iterations() * kRecords));
}
BENCHMARK(BM_HwSourceReadBlock);

void BM_NaiveReadBlock(benchmark::State& st) {
  Rig rig;
  const int fd = ::open(rig.tree.node_path().c_str(), O_RDONLY | O_NONBLOCK);
  const std::array<std::string, 5> text = {kTypes[0], kTypes[1], kTypes[2], kTypes[3], kTypes[4]};
  std::vector<std::byte> buf(kRecords * 16);
  std::vector<calib::Sample> out(kRecords);
  for (auto _ : st) {
    st.PauseTiming();
    std::vector<std::uint8_t> bytes;
    for (std::size_t k = 0; k < kRecords; ++k) {
      const auto r = Rig::record({1, 2, 3, 4}, static_cast<std::int64_t>(k) * kMs);
      bytes.insert(bytes.end(), r.begin(), r.end());
    }
    rig.tree.push(bytes);
    st.ResumeTiming();
    const ssize_t n = ::read(fd, buf.data(), buf.size());
    for (ssize_t r = 0; r < n / 16; ++r) {
      const std::byte* p = buf.data() + r * 16;
      std::array<double, 5> v{};
      for (std::size_t c = 0; c < 5; ++c) {
        v[c] = static_cast<double>(decode_scan_value(*parse_scan_type(text[c]), p + kOffsets[c]));
      }
      auto& s = out[static_cast<std::size_t>(r)];
      s = {v[4] * 1e-9, v[0] * kScales[0] * 1e-3, v[1] * kScales[1] * 1e-3,
           v[2] * kScales[2] * 1e-3, v[3] * kScales[3] * 1e-3};
    }
    benchmark::DoNotOptimize(out.data());
  }
  ::close(fd);
  st.SetItemsProcessed(static_cast<std::int64_t>(st.iterations() * kRecords));
}
BENCHMARK(BM_NaiveReadBlock);

}  // namespace
}  // namespace agw::gateway::source::hw::test

BENCHMARK_MAIN();
