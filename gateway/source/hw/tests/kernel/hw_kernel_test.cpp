// HwSource against a real kernel IIO driver: the max1363 driver (a MAX11605, 8-bit, 12 channels)
// on an i2c-stub bus, inside the user-mode Linux guest of scripts/vcan-run (Debian's
// user-mode-linux ships industrialio, max1363 and i2c-stub as modules). Real sysfs, real
// attribute names, real kernel errors — but no real ADC and no sensor: the "conversions" are
// bytes preset in the stub's register file through /dev/i2c-0.
//
// Run: scripts/vcan-run --mode uml -- build/gateway/source/hw/agw_source_hw_kernel_test
// (ctest does this). Outside the guest every test fails, saying so.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <linux/i2c-dev.h>
#include <linux/i2c.h>
#include <sys/ioctl.h>
#include <sys/syscall.h>
#include <sys/utsname.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "gateway/source/hw/hw_source.hpp"
#include "gateway/source/tests/source_test_support.hpp"

namespace agw::gateway::source::hw {
namespace {

namespace fs = std::filesystem;
constexpr const char* kRoot = "/sys/bus/iio/devices";
constexpr const char* kBus = "/sys/bus/i2c/devices/i2c-0";
constexpr std::int64_t kMs = 1'000'000;

std::string modules_dir() {
  utsname u{};
  ::uname(&u);
  return std::string("/usr/lib/uml/modules/") + u.release + "/kernel/drivers/";
}

std::string load_module(const std::string& rel, const char* params = "") {
  const std::string path = modules_dir() + rel;
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return path + ": " + std::strerror(errno);
  const long r = ::syscall(SYS_finit_module, fd, params, 0);
  const int e = errno;
  ::close(fd);
  if (r != 0 && e != EEXIST) return "finit_module " + path + ": " + std::strerror(e);
  return {};
}

std::string write_sysfs(const std::string& path, const std::string& value) {
  std::ofstream f(path);
  f << value << '\n';
  f.flush();
  return f ? std::string{} : "write " + path + " failed";
}

std::string slurp(const std::string& path) {
  std::ifstream f(path);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

// Fills the i2c-stub register file: register r holds 7·r + 13 (mod 256), so every channel
// converts to some non-zero byte that the test can read back through sysfs.
std::string preset_registers() {
  const int fd = ::open("/dev/i2c-0", O_RDWR | O_CLOEXEC);
  if (fd < 0) return std::string("/dev/i2c-0: ") + std::strerror(errno);
  std::string err;
  if (::ioctl(fd, I2C_SLAVE_FORCE, 0x64) < 0) err = "I2C_SLAVE_FORCE failed";
  for (int reg = 0; reg < 256 && err.empty(); ++reg) {
    i2c_smbus_data d{};
    d.byte = static_cast<unsigned char>(7 * reg + 13);
    i2c_smbus_ioctl_data a{I2C_SMBUS_WRITE, static_cast<unsigned char>(reg), I2C_SMBUS_BYTE_DATA,
                           &d};
    if (::ioctl(fd, I2C_SMBUS, &a) < 0)
      err = std::string("I2C_SMBUS write: ") + std::strerror(errno);
  }
  ::close(fd);
  return err;
}

bool adc_present() {
  for (const auto& e : fs::directory_iterator(kRoot)) {
    if (slurp((e.path() / "name").string()).starts_with("max11605")) return true;
  }
  return false;
}

std::string add_adc() {
  if (adc_present()) return {};
  if (auto e = write_sysfs(std::string(kBus) + "/new_device", "max11605 0x64"); !e.empty())
    return e;
  for (int i = 0; i < 100 && !adc_present(); ++i)
    ::usleep(10'000);
  return adc_present() ? std::string{} : "max11605 did not appear under /sys/bus/iio/devices";
}

std::string remove_adc() {
  return write_sysfs(std::string(kBus) + "/delete_device", "0x64");
}

class KernelIio : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    if (!fs::exists(modules_dir())) {
      setup_error_ = "not inside the user-mode Linux guest (" + modules_dir() +
                     " missing): run through scripts/vcan-run --mode uml";
      return;
    }
    for (const char* m :
         {"i2c/i2c-core.ko", "i2c/i2c-dev.ko", "iio/industrialio.ko", "iio/buffer/kfifo_buf.ko",
          "iio/buffer/industrialio-triggered-buffer.ko", "iio/adc/max1363.ko"}) {
      if (auto e = load_module(m); !e.empty()) {
        setup_error_ = e;
        return;
      }
    }
    if (auto e = load_module("i2c/i2c-stub.ko", "chip_addr=0x64"); !e.empty()) {
      setup_error_ = e;
      return;
    }
    if (auto e = add_adc(); !e.empty()) {
      setup_error_ = e;
      return;
    }
    setup_error_ = preset_registers();
  }
  void SetUp() override {
    ASSERT_TRUE(setup_error_.empty()) << setup_error_;
    ASSERT_TRUE(add_adc().empty());
  }

  static HwSourceConfig polled() {
    HwSourceConfig c;
    c.device = "max11605";
    c.capture = CaptureMode::kPolledRaw;
    c.gpio_chip.clear();  // no GPIO chip in the guest
    c.orientation = Orientation::kTiMeasured;
    return c;
  }

  static std::string dev_dir_of(const HwSource& s) {
    return std::string(kRoot) + "/" + std::string(s.name().substr(3));  // "hw:iio:deviceN"
  }

  static inline std::string setup_error_;
};

TEST_F(KernelIio, PolledRawReadsTheDriversValuesInVolts) {
  HwSource src(polled());
  ASSERT_TRUE(started(src.start()));
  ASSERT_TRUE(src.name().starts_with("hw:iio:device")) << src.name();
  const std::string dir = dev_dir_of(src);
  // Independent reading through sysfs, channel by channel (the driver re-sends its config on
  // every channel change, so each channel reads the same stub register each time).
  double expect[4];
  const double scale = std::stod(slurp(dir + "/in_voltage_scale"));  // shared: mV per LSB
  for (int ch = 0; ch < 4; ++ch) {
    expect[ch] =
        std::stod(slurp(dir + "/in_voltage" + std::to_string(ch) + "_raw")) * scale / 1000.0;
  }
  std::vector<calib::Sample> out(4);
  auto n = src.read(out, 1000 * kMs);
  ASSERT_TRUE(n.has_value()) << n.error().message();
  ASSERT_EQ(*n, 1u);
  // (tolerance: the same double arithmetic on the same integers)
  EXPECT_NEAR(out[0].sin_p, expect[0], 1e-12);
  EXPECT_NEAR(out[0].sin_n, expect[1], 1e-12);
  EXPECT_NEAR(out[0].cos_p, expect[3], 1e-12);  // kTiMeasured: cos_p ← COS_N (channel 3)
  EXPECT_NEAR(out[0].cos_n, expect[2], 1e-12);
  EXPECT_GT(out[0].sin_p + out[0].sin_n + out[0].cos_p + out[0].cos_n, 0.0)
      << "all zero: the stub registers were not preset";
}

TEST_F(KernelIio, BufferedSetUpRunsUntilTheMissingTrigger) {
  HwSourceConfig c = polled();
  c.capture = CaptureMode::kBuffered;
  c.buffer_length = 64;
  HwSource src(c);
  const auto failed = src.start();
  ASSERT_FALSE(failed);
  const std::error_code ec = failed.error().code;
  const std::string& what = failed.error().message;
  // Everything up to buffer/enable worked on the real kernel (scan elements of type
  // "be:u8/8>>0" enabled, the 20-odd others disabled, length written, node opened); the
  // kernel then refuses to enable a triggered buffer without a trigger.
  EXPECT_EQ(ec, std::errc::invalid_argument) << what;
  EXPECT_NE(what.find("buffer/enable: Invalid argument) — is a trigger set?"), std::string::npos)
      << what;
  const std::string dir = std::string(kRoot) + "/iio:device0";
  if (fs::exists(dir + "/scan_elements")) {
    EXPECT_EQ(slurp(dir + "/scan_elements/in_voltage5_en"), "0\n");
    EXPECT_EQ(slurp(dir + "/buffer/length"), "64\n");
  }
}

TEST_F(KernelIio, UnknownTriggerIsCaughtByReadingItBack) {
  // The kernel takes an unknown trigger name without an error when none is set.
  HwSourceConfig c = polled();
  c.capture = CaptureMode::kBuffered;
  c.trigger = "no-such-trigger";
  HwSource src(c);
  const auto failed = src.start();
  ASSERT_FALSE(failed);
  const std::string& what = failed.error().message;
  EXPECT_EQ(failed.error().code, make_error_code(HwErrc::kDeviceNotFound)) << what;
  EXPECT_NE(what.find("trigger 'no-such-trigger' not found"), std::string::npos) << what;
}

TEST_F(KernelIio, MissingDeviceListsTheRealOnes) {
  HwSourceConfig c = polled();
  c.device = "ads1015";
  HwSource src(c);
  const auto failed = src.start();
  ASSERT_FALSE(failed);
  const std::string& what = failed.error().message;
  EXPECT_EQ(failed.error().code, make_error_code(HwErrc::kDeviceNotFound)) << what;
  EXPECT_NE(what.find("IIO device 'ads1015' not found: no /sys/bus/iio/devices/iio:device*/name "
                      "says 'ads1015' (found 'max11605' (iio:device"),
            std::string::npos)
      << what;
}

TEST_F(KernelIio, UnbindIsALossAndRebindAReconnect) {
  HwSourceConfig c = polled();
  c.reconnect_interval = std::chrono::milliseconds(100);
  HwSource src(c);
  ASSERT_TRUE(started(src.start()));
  std::vector<calib::Sample> out(4);
  std::int64_t now = 1000 * kMs;
  ASSERT_EQ(src.read(out, now).value_or(0), 1u);

  ASSERT_EQ(remove_adc(), "");  // the driver unbinds: sysfs attributes return ENODEV
  now += 10 * kMs;
  auto r = src.read(out, now);
  ASSERT_FALSE(r.has_value());
  EXPECT_EQ(r.error(), make_error_code(HwErrc::kDeviceLost));
  EXPECT_EQ(src.counters().read_errors, 1u);
  now += 200 * kMs;
  EXPECT_FALSE(src.read(out, now).has_value());  // still gone

  ASSERT_EQ(add_adc(), "");
  now += 200 * kMs;
  r = src.read(out, now);
  ASSERT_TRUE(r.has_value()) << r.error().message();
  EXPECT_EQ(*r, 1u);
  EXPECT_EQ(src.counters().reconnects, 1u);
  EXPECT_GE(src.hw_counters().reconnect_attempts, 2u);
}

}  // namespace
}  // namespace agw::gateway::source::hw
