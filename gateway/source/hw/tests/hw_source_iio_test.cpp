// HwSource's IIO path against a sysfs-like tree built by the test (real attribute names) and a
// FIFO standing in for /dev/iio:deviceN: set-up, decoding of the declared formats, partial
// records, overruns, loss and reconnection, the polled _raw fallback, and start-up messages.
#include <gtest/gtest.h>
#include <poll.h>

#include <cmath>

#include "gateway/source/hw/hw_source.hpp"
#include "gateway/source/hw/tests/hw_rig.hpp"
#include "gateway/source/tests/source_test_support.hpp"

namespace agw::gateway::source::hw::test {
namespace {

constexpr double kVoltTol = 1e-12;  // pure arithmetic on exact inputs: rounding only

std::vector<calib::Sample> read_all(HwSource& src, std::int64_t now, std::size_t max = 64) {
  std::vector<calib::Sample> out(max);
  auto n = src.read(out, now);
  EXPECT_TRUE(n.has_value()) << (n ? "" : n.error().message());
  out.resize(n.value_or(0));
  return out;
}

void expect_pins(const calib::Sample& s, const Raw& r) {
  // Orientation kTiMeasured: sin_p/sin_n straight, cos_p ← COS_N, cos_n ← COS_P.
  const auto v = volts(r);
  EXPECT_NEAR(s.sin_p, v[0], kVoltTol);
  EXPECT_NEAR(s.sin_n, v[1], kVoltTol);
  EXPECT_NEAR(s.cos_p, v[3], kVoltTol);
  EXPECT_NEAR(s.cos_n, v[2], kVoltTol);
}

TEST(HwSourceIio, StartConfiguresTheDevice) {
  Rig rig;
  auto src = rig.make();
  ASSERT_TRUE(started(src.start()));
  EXPECT_EQ(src.name(), "hw:iio:device0");
  EXPECT_EQ(rig.tree.read("buffer/enable"), "1");
  EXPECT_EQ(rig.tree.read("buffer/length"), "256");
  EXPECT_EQ(rig.tree.read("trigger/current_trigger"), "tmag-trig");
  EXPECT_EQ(rig.tree.read("sampling_frequency"), "1000");
  EXPECT_EQ(rig.tree.read("current_timestamp_clock"), "monotonic");
  for (int i = 0; i < 4; ++i) {
    EXPECT_EQ(rig.tree.read("scan_elements/in_voltage" + std::to_string(i) + "_en"), "1") << i;
  }
  EXPECT_EQ(rig.tree.read("scan_elements/in_voltage4_en"), "0");  // not ours: disabled
  EXPECT_EQ(rig.tree.read("scan_elements/in_timestamp_en"), "1");
  EXPECT_GE(src.poll_fd(), 0);
  src.stop();
  EXPECT_EQ(rig.tree.read("buffer/enable"), "0");
  src.stop();  // twice is fine
}

TEST(HwSourceIio, DecodesEveryDeclaredFormatToVolts) {
  Rig rig;
  auto src = rig.make();
  ASSERT_TRUE(started(src.start()));
  const std::vector<Raw> raws = {{2047, 65535, 8191, 1023},  // positive full scale
                                 {-2048, 0, -8192, 0},       // negative full scale
                                 {-1, 0x1234, -100, 512},    // signed −1, offset cancels
                                 {1000, 40000, 3000, 700}};
  for (std::size_t i = 0; i < raws.size(); ++i) {
    rig.push(raws[i], 5000 * kMs + static_cast<std::int64_t>(i) * kMs);
  }
  auto s = read_all(src, rig.now);
  ASSERT_EQ(s.size(), raws.size());
  for (std::size_t i = 0; i < raws.size(); ++i) {
    expect_pins(s[i], raws[i]);
    EXPECT_DOUBLE_EQ(s[i].t_s, 5.0 + 0.001 * static_cast<double>(i));
    EXPECT_FALSE(s[i].has_quadrant_count);
  }
  // A spot check against numbers worked out by hand: raw 2047 · 0.805664062 mV = 1.649194 V;
  // (−100 − 100) · 0.2 mV = −0.04 V.
  EXPECT_NEAR(s[0].sin_p, 1.649194335, 1e-9);
  EXPECT_NEAR(s[2].cos_n, -0.04, 1e-12);
  EXPECT_EQ(src.counters().samples, raws.size());
  EXPECT_EQ(src.counters().short_reads, 0u);
}

TEST(HwSourceIio, PartialRecordsAreKeptForTheNextRead) {
  Rig rig;
  auto src = rig.make();
  ASSERT_TRUE(started(src.start()));
  auto a = Rig::record({11, 12, 13, 14}, 10 * kMs);
  auto b = Rig::record({21, 22, 23, 24}, 11 * kMs);
  std::vector<std::uint8_t> first(a);
  first.insert(first.end(), b.begin(), b.begin() + 5);  // 1 record + 5 bytes
  rig.tree.push(first);
  auto s1 = read_all(src, rig.now);
  ASSERT_EQ(s1.size(), 1u);
  expect_pins(s1[0], {11, 12, 13, 14});
  EXPECT_EQ(src.counters().short_reads, 1u);
  EXPECT_TRUE(src.take_flags() & hw_flag::kShortRead);
  rig.tree.push(std::vector<std::uint8_t>(b.begin() + 5, b.end()));
  auto s2 = read_all(src, rig.now);
  ASSERT_EQ(s2.size(), 1u);
  expect_pins(s2[0], {21, 22, 23, 24});
  EXPECT_DOUBLE_EQ(s2[0].t_s, 0.011);
  EXPECT_EQ(src.counters().short_reads, 1u);
}

TEST(HwSourceIio, ReadsNoMoreThanTheCallerHasRoomFor) {
  Rig rig;
  auto src = rig.make();
  ASSERT_TRUE(started(src.start()));
  for (int i = 0; i < 10; ++i)
    rig.push({i, i, i, i}, (20 + i) * kMs);
  EXPECT_EQ(read_all(src, rig.now, 3).size(), 3u);
  auto rest = read_all(src, rig.now, 64);
  ASSERT_EQ(rest.size(), 7u);
  expect_pins(rest[0], {3, 3, 3, 3});
}

TEST(HwSourceIio, TimestampGapsCountLostSamples) {
  Rig rig;
  auto src = rig.make();
  ASSERT_TRUE(started(src.start()));
  for (std::int64_t t : {1, 2, 3, 8, 9})
    rig.push({0, 0, 0, 0}, t * kMs);  // 4, 5, 6, 7 lost
  EXPECT_EQ(read_all(src, rig.now).size(), 5u);
  EXPECT_EQ(src.counters().overruns, 4u);
  EXPECT_EQ(src.hw_counters().timestamp_gaps, 1u);
  EXPECT_TRUE(src.take_flags() & hw_flag::kOverrun);
}

TEST(HwSourceIio, NonIncreasingTimestampsAreDropped) {
  Rig rig;
  auto src = rig.make();
  ASSERT_TRUE(started(src.start()));
  for (std::int64_t t : {1, 2, 2, 1, 3})
    rig.push({0, 0, 0, 0}, t * kMs);
  auto s = read_all(src, rig.now);
  ASSERT_EQ(s.size(), 3u);
  EXPECT_DOUBLE_EQ(s[2].t_s, 0.003);
  EXPECT_EQ(src.hw_counters().bad_timestamps, 2u);
}

TEST(HwSourceIio, WithoutTimestampChannelTimeIsTheReadTime) {
  Rig rig;
  rig.cfg.use_timestamp = false;
  auto src = rig.make();
  ASSERT_TRUE(started(src.start()));
  EXPECT_EQ(rig.tree.read("scan_elements/in_timestamp_en"), "0");
  // 4 channels of 2 bytes, no timestamp: 8-byte records.
  std::vector<std::uint8_t> recs;
  for (int i = 0; i < 3; ++i) {
    auto r = Rig::record({i, i, i, i}, 0);
    recs.insert(recs.end(), r.begin(), r.begin() + 8);
  }
  rig.tree.push(recs);
  auto s = read_all(src, rig.now);
  ASSERT_EQ(s.size(), 3u);
  // the newest record is "now", the older ones one period (1 ms) apart
  EXPECT_DOUBLE_EQ(s[2].t_s, 1.0);
  EXPECT_DOUBLE_EQ(s[1].t_s, 0.999);
  EXPECT_DOUBLE_EQ(s[0].t_s, 0.998);
  expect_pins(s[1], {1, 1, 1, 1});
}

TEST(HwSourceIio, PollFdBecomesReadableWithData) {
  Rig rig;
  auto src = rig.make();
  ASSERT_TRUE(started(src.start()));
  (void)read_all(src, rig.now);  // drains the timers
  pollfd p{src.poll_fd(), POLLIN, 0};
  rig.push({1, 2, 3, 4}, kMs);
  ASSERT_EQ(::poll(&p, 1, 1000), 1);
  EXPECT_EQ(read_all(src, rig.now).size(), 1u);
}

TEST(HwSourceIio, DeviceLostThenBack) {
  Rig rig;
  auto src = rig.make();
  ASSERT_TRUE(started(src.start()));
  rig.push({1, 1, 1, 1}, kMs);
  ASSERT_EQ(read_all(src, rig.now).size(), 1u);

  rig.tree.remove();  // driver unbound: sysfs entry and node gone
  std::vector<calib::Sample> out(8);
  rig.now += 400 * kMs;  // within data_timeout (500 ms): just no data yet
  auto r = src.read(out, rig.now);
  ASSERT_TRUE(r.has_value());
  EXPECT_EQ(*r, 0u);
  rig.now += 200 * kMs;
  r = src.read(out, rig.now);
  ASSERT_FALSE(r.has_value());
  EXPECT_EQ(r.error(), make_error_code(HwErrc::kDeviceLost));
  EXPECT_EQ(src.counters().read_errors, 1u);
  EXPECT_TRUE(src.device_lost());
  EXPECT_TRUE(src.take_flags() & hw_flag::kDeviceLost);

  // Still gone at the next attempt: an error, no crash, no new read error counted.
  rig.now += 1000 * kMs;
  r = src.read(out, rig.now);
  ASSERT_FALSE(r.has_value());
  EXPECT_EQ(src.hw_counters().reconnect_attempts, 1u);
  EXPECT_EQ(src.counters().reconnects, 0u);

  // The device returns (same name, fresh attributes).
  rig.tree.create();
  Rig::add_channels(rig.tree);
  rig.tree.make_fifo();
  rig.now += 500 * kMs;  // before the next attempt is due
  EXPECT_FALSE(src.read(out, rig.now).has_value());
  rig.now += 600 * kMs;
  rig.push({7, 7, 7, 7}, rig.now - kMs);
  r = src.read(out, rig.now);
  ASSERT_TRUE(r.has_value()) << r.error().message();
  EXPECT_EQ(src.counters().reconnects, 1u);
  EXPECT_EQ(rig.tree.read("buffer/enable"), "1");  // configured again
  ASSERT_EQ(*r, 1u);
  expect_pins(out[0], {7, 7, 7, 7});
  EXPECT_TRUE(src.take_flags() & hw_flag::kReconnected);
  EXPECT_EQ(src.counters().overruns, 0u);  // the outage is a loss, not an overrun
}

TEST(HwSourceIio, SilentDeviceTimesOut) {
  Rig rig;
  auto src = rig.make();
  ASSERT_TRUE(started(src.start()));
  std::vector<calib::Sample> out(8);
  ASSERT_TRUE(src.read(out, rig.now).has_value());
  auto r = src.read(out, rig.now + 501 * kMs);  // present but no data (trigger stopped?)
  ASSERT_FALSE(r.has_value());
  EXPECT_EQ(r.error(), make_error_code(HwErrc::kDataTimeout));
  EXPECT_EQ(src.counters().read_errors, 1u);
}

TEST(HwSourceIio, ReadErrorIsCountedNotFatal) {
  Rig rig;
  std::filesystem::remove(rig.tree.node_path());
  std::filesystem::create_directory(rig.tree.node_path());  // read() → EISDIR
  auto src = rig.make();
  ASSERT_TRUE(started(src.start()));
  std::vector<calib::Sample> out(8);
  auto r = src.read(out, rig.now);
  ASSERT_FALSE(r.has_value());
  EXPECT_EQ(r.error(), make_error_code(HwErrc::kDeviceLost));
  EXPECT_EQ(src.counters().read_errors, 1u);
  EXPECT_FALSE(src.read(out, rig.now + 1).has_value());
}

TEST(HwSourceIio, DifferentialChannelsUseTheSharedDifferentialScale) {
  TempDir tmp;
  IioTree tree(tmp, "iio:device2", "diff-adc");
  tree.add_scan("in_voltage0-voltage1", 0, "le:s16/16>>0");
  tree.add_scan("in_voltage2-voltage3", 1, "be:s16/16>>0");
  tree.write("in_voltage-voltage_scale", "0.125");
  tree.add_timestamp(2);
  tree.make_fifo();
  HwSourceConfig cfg;
  cfg.sysfs_root = tree.sysfs_root();
  cfg.dev_dir = tree.dev_dir();
  cfg.device = "diff-adc";
  cfg.channels = {"in_voltage0-voltage1", "", "in_voltage2-voltage3", ""};
  cfg.gpio_chip.clear();
  cfg.orientation = Orientation::kTiMeasured;
  HwSource src(cfg);
  ASSERT_TRUE(started(src.start()));
  std::vector<std::uint8_t> rec(16, 0);
  put(rec, 0, stored(-800, 16, 0), 2, false);
  put(rec, 2, stored(1200, 16, 0), 2, true);
  put(rec, 8, 77 * kMs, 8, false);
  tree.push(rec);
  auto s = read_all(src, 0);
  ASSERT_EQ(s.size(), 1u);
  EXPECT_NEAR(s[0].sin_diff(), -800 * 0.125e-3, kVoltTol);
  // cos_diff = −COS (pin_mapping.hpp): the COS pair measured as 1200 LSB
  EXPECT_NEAR(s[0].cos_diff(), -1200 * 0.125e-3, kVoltTol);
  EXPECT_EQ(src.name(), "hw:iio:device2");
}

TEST(HwSourceIio, SharedPrefixDropsChannelNumbers) {
  EXPECT_EQ(shared_attr_prefix("in_voltage0").view(), "in_voltage");
  EXPECT_EQ(shared_attr_prefix("in_voltage12").view(), "in_voltage");
  EXPECT_EQ(shared_attr_prefix("in_voltage0-voltage1").view(), "in_voltage-voltage");
  EXPECT_EQ(shared_attr_prefix("in_voltage3_supply").view(), "in_voltage_supply");
}

TEST(HwSourceIio, PolledRawFallback) {
  Rig rig;
  rig.cfg.capture = CaptureMode::kPolledRaw;
  rig.cfg.sampling_frequency_hz = 100.0;
  rig.tree.remove_attr("buffer/enable");  // an ADC without buffer support
  rig.tree.write("in_voltage0_raw", "100");
  rig.tree.write("in_voltage1_raw", "200");
  rig.tree.write("in_voltage2_raw", "300");
  rig.tree.write("in_voltage3_raw", "400");
  auto src = rig.make();
  ASSERT_TRUE(started(src.start()));
  EXPECT_EQ(src.poll_fd(), -1);  // read on the gateway's timer
  auto s = read_all(src, rig.now);
  ASSERT_EQ(s.size(), 1u);
  expect_pins(s[0], {100, 200, 300, 400});
  EXPECT_DOUBLE_EQ(s[0].t_s, 1.0);
  EXPECT_EQ(read_all(src, rig.now + 5 * kMs).size(), 0u);  // not due (10 ms period)
  rig.tree.write("in_voltage0_raw", "-7");
  s = read_all(src, rig.now + 10 * kMs);
  ASSERT_EQ(s.size(), 1u);
  expect_pins(s[0], {-7, 200, 300, 400});
  // a late tick: 20 and 30 ms were missed
  EXPECT_EQ(read_all(src, rig.now + 45 * kMs).size(), 1u);
  EXPECT_EQ(src.counters().overruns, 2u);
  EXPECT_EQ(read_all(src, rig.now + 49 * kMs).size(), 0u);
  EXPECT_EQ(read_all(src, rig.now + 50 * kMs).size(), 1u);
}

// ---- start-up failures: the message names exactly what is missing

struct StartFailure {
  const char* title;
  void (*arrange)(Rig&);
  HwErrc code;
  const char* must_contain;  ///< relative to the tree; "{root}" / "{dev}" are substituted
};

void PrintTo(const StartFailure& f, std::ostream* os) {
  *os << f.title;
}

std::string expand(std::string s, const Rig& rig) {
  auto sub = [&](const std::string& key, const std::string& val) {
    for (auto p = s.find(key); p != std::string::npos; p = s.find(key))
      s.replace(p, key.size(), val);
  };
  sub("{root}", rig.tree.sysfs_root());
  sub("{dev}", rig.tree.dev_dir());
  return s;
}

class HwSourceStartFailure : public ::testing::TestWithParam<StartFailure> {};

TEST_P(HwSourceStartFailure, NamesWhatIsMissing) {
  const auto& p = GetParam();
  Rig rig;
  p.arrange(rig);
  auto src = rig.make();
  const auto failed = src.start();
  ASSERT_FALSE(failed) << p.title;
  const std::error_code ec = failed.error().code;
  const std::string& what = failed.error().message;
  EXPECT_EQ(ec, make_error_code(p.code)) << what;
  const std::string want = expand(p.must_contain, rig);
  EXPECT_NE(what.find(want), std::string::npos) << "message: " << what << "\nwanted: " << want;
  EXPECT_TRUE(what.starts_with("hw: ")) << what;
  // nothing left enabled or open
  if (std::filesystem::exists(rig.tree.dir_path() / "buffer/enable")) {
    EXPECT_EQ(rig.tree.read("buffer/enable"), "0");
  }
  std::vector<calib::Sample> out(4);
  EXPECT_EQ(src.read(out, 0).error(), make_error_code(source::SourceErrc::kNotStarted));
}

INSTANTIATE_TEST_SUITE_P(
    Cases, HwSourceStartFailure,
    ::testing::Values(
        StartFailure{"no device of that name", [](Rig& r) { r.cfg.device = "ads7953"; },
                     HwErrc::kDeviceNotFound,
                     "IIO device 'ads7953' not found: no {root}/iio:device*/name says 'ads7953' "
                     "(found 'tmag-adc' (iio:device0))"},
        StartFailure{"no IIO at all",
                     [](Rig& r) { r.cfg.sysfs_root = r.tree.sysfs_root() + "-none"; },
                     HwErrc::kDeviceNotFound, "{root}-none cannot be opened"},
        StartFailure{"path that does not exist",
                     [](Rig& r) { r.cfg.device = r.tree.sysfs_root() + "/iio:device7"; },
                     HwErrc::kDeviceNotFound, "IIO device {root}/iio:device7 does not exist"},
        StartFailure{"directory name that does not exist",
                     [](Rig& r) { r.cfg.device = "iio:device3"; }, HwErrc::kDeviceNotFound,
                     "IIO device {root}/iio:device3 does not exist"},
        StartFailure{"device node missing",
                     [](Rig& r) { std::filesystem::remove(r.tree.node_path()); },
                     HwErrc::kDeviceNodeMissing, "{dev}/iio:device0 does not exist"},
        StartFailure{"scan element missing", [](Rig& r) { r.cfg.channels.cos_n = "in_voltage9"; },
                     HwErrc::kAttributeMissing,
                     "no scan element in_voltage9 for cos_n "
                     "({root}/iio:device0/scan_elements/in_voltage9_en missing"},
        StartFailure{"no scale", [](Rig& r) { r.tree.remove_attr("in_voltage_scale"); },
                     HwErrc::kAttributeMissing,
                     "has neither {root}/iio:device0/in_voltage1_scale nor "
                     "{root}/iio:device0/in_voltage_scale"},
        StartFailure{"unknown scan type",
                     [](Rig& r) { r.tree.write("scan_elements/in_voltage2_type", "le:f32/32>>0"); },
                     HwErrc::kScanTypeInvalid,
                     "{root}/iio:device0/scan_elements/in_voltage2_type = 'le:f32/32>>0'"},
        StartFailure{"no buffer", [](Rig& r) { r.tree.remove_attr("buffer/enable"); },
                     HwErrc::kAttributeMissing,
                     "has no buffer ({root}/iio:device0/buffer/enable missing); use the polled"},
        StartFailure{"polled without _raw", [](Rig& r) { r.cfg.capture = CaptureMode::kPolledRaw; },
                     HwErrc::kAttributeMissing,
                     "no channel in_voltage0 for sin_p ({root}/iio:device0/in_voltage0_raw"},
        StartFailure{"unparsable scale", [](Rig& r) { r.tree.write("in_voltage0_scale", "fast"); },
                     HwErrc::kAttributeInvalid, "{root}/iio:device0/in_voltage0_scale unparsable"},
        StartFailure{"GPIO chip missing", [](Rig& r) { r.gpio.fail_open = true; },
                     HwErrc::kGpioUnavailable, "hw: GPIO chip fake cannot be opened"},
        StartFailure{"empty device", [](Rig& r) { r.cfg.device.clear(); }, HwErrc::kConfigInvalid,
                     "hw: config: device: empty"}),
    [](const ::testing::TestParamInfo<StartFailure>& param_info) {
      std::string n = param_info.param.title;
      for (auto& c : n)
        c = std::isalnum(static_cast<unsigned char>(c)) ? c : '_';
      return n;
    });

TEST(HwSourceIio, MissingGpioChipThroughLibgpiodNamesTheDeviceNode) {
  // The real libgpiod opener: this machine has no /dev/gpiochip97.
  Rig rig;
  rig.cfg.gpio_chip = "gpiochip97";
  HwSource src(rig.cfg);  // default opener: libgpiod
  const auto failed = src.start();
  ASSERT_FALSE(failed);
  const std::string& what = failed.error().message;
  ASSERT_EQ(failed.error().code, make_error_code(HwErrc::kGpioUnavailable)) << what;
  EXPECT_NE(what.find("hw: GPIO chip /dev/gpiochip97 cannot be opened"), std::string::npos) << what;
  EXPECT_EQ(rig.tree.read("buffer/enable"), "0");  // the ADC was released again
}

}  // namespace
}  // namespace agw::gateway::source::hw::test
