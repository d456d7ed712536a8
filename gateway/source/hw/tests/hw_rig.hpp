// Test support: an IIO tree with the four TMAG outputs on four channels in four different
// formats (signed/shifted little-endian, big-endian unsigned, big-endian signed shifted with an
// offset, unsigned with garbage high bits), a timestamp channel, an unused enabled channel, a
// FIFO as the device node, and a fake GPIO chip.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "gateway/source/hw/hw_source.hpp"
#include "gateway/source/hw/tests/fake_gpio.hpp"
#include "gateway/source/hw/tests/iio_tree.hpp"

namespace agw::gateway::source::hw::test {

inline constexpr unsigned kQ0Line = 3, kQ1Line = 4, kTurnsLine = 5, kSleepLine = 6;
inline constexpr std::int64_t kMs = 1'000'000;

// Scales (mV per LSB) and offsets as the attributes say them.
inline constexpr double kScale0 = 0.805664062;        // in_voltage0_scale (3300 mV / 4096)
inline constexpr double kScaleShared = 0.0503540039;  // in_voltage_scale (3300 mV / 65536)
inline constexpr double kScale2 = 0.2, kOffset2 = -100.0;
inline constexpr double kScale3 = 3.22265625;  // 3300 / 1024

struct Raw {
  std::int64_t sin_p = 0, sin_n = 0, cos_p = 0, cos_n = 0;
};

/// Expected volts per the IIO ABI: (raw + offset) · scale / 1000.
inline std::array<double, 4> volts(const Raw& r) {
  return {static_cast<double>(r.sin_p) * kScale0 / 1000.0,
          static_cast<double>(r.sin_n) * kScaleShared / 1000.0,
          (static_cast<double>(r.cos_p) + kOffset2) * kScale2 / 1000.0,
          static_cast<double>(r.cos_n) * kScale3 / 1000.0};
}

struct Rig {
  TempDir tmp;
  IioTree tree{tmp};
  FakeGpio gpio;
  std::int64_t now = 1000 * kMs;
  HwSourceConfig cfg;

  Rig() {
    gpio.clock = &now;
    add_channels(tree);
    tree.make_fifo();
    cfg.sysfs_root = tree.sysfs_root();
    cfg.dev_dir = tree.dev_dir();
    cfg.device = "tmag-adc";
    cfg.sampling_frequency_hz = 1000.0;
    cfg.trigger = "tmag-trig";
    cfg.buffer_length = 256;
    cfg.gpio_chip = "fake";
    cfg.q0.offset = kQ0Line;
    cfg.q1.offset = kQ1Line;
    cfg.orientation = Orientation::kTiMeasured;  // tests read the pins back; mapping tested apart
  }

  static void add_channels(IioTree& t) {
    t.add_scan("in_voltage0", 0, "le:s12/16>>4");
    t.write("in_voltage0_scale", "0.805664062");
    t.add_scan("in_voltage1", 1, "be:u16/16>>0");
    t.write("in_voltage_scale", "0.0503540039");  // shared: in_voltage1 has no own scale
    t.add_scan("in_voltage2", 2, "be:s14/16>>2");
    t.write("in_voltage2_scale", "0.2");
    t.write("in_voltage2_offset", "-100");
    t.add_scan("in_voltage3", 3, "le:u10/16>>0");
    t.write("in_voltage3_scale", "3.22265625");
    t.add_scan("in_voltage4", 4, "le:u16/16>>0", /*enabled=*/true);  // must be switched off
    t.add_timestamp(5);
  }

  /// One 16-byte record: s16@0, u16@2, s16@4, u16@6, timestamp@8 (hand-computed layout).
  static std::vector<std::uint8_t> record(const Raw& r, std::int64_t ts_ns) {
    std::vector<std::uint8_t> rec(16, 0);
    put(rec, 0, stored(r.sin_p, 12, 4) | 0x5, 2, false);  // low nibble: ADC garbage
    put(rec, 2, stored(r.sin_n, 16, 0), 2, true);
    put(rec, 4, stored(r.cos_p, 14, 2) | 0x2, 2, true);      // below the shift: garbage
    put(rec, 6, stored(r.cos_n, 10, 0) | 0xA800, 2, false);  // above the 10 bits: garbage
    put(rec, 8, static_cast<std::uint64_t>(ts_ns), 8, false);
    return rec;
  }

  void push(const Raw& r, std::int64_t ts_ns) { tree.push(record(r, ts_ns)); }

  HwSource make() { return HwSource(cfg, fake_opener(gpio)); }
};

}  // namespace agw::gateway::source::hw::test
