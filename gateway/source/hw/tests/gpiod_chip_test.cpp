// The libgpiod implementation against this machine's /dev: it has no GPIO chip, so these are
// the failure paths — each must fail cleanly with a message naming the device node.
#include "gateway/source/hw/gpiod_chip.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "gateway/source/hw/hw_status.hpp"

namespace agw::gateway::source::hw {
namespace {

void expect_fails(std::string_view chip, const std::string& must_contain) {
  auto c = open_gpiod_chip(chip);
  ASSERT_FALSE(c.has_value()) << chip << " opened?";
  EXPECT_EQ(c.error().code, make_error_code(HwErrc::kGpioUnavailable));
  EXPECT_NE(c.error().message.find(must_contain), std::string::npos)
      << "message: " << c.error().message;
}

TEST(GpiodChip, MissingChipNamesItsDeviceNode) {
  ASSERT_FALSE(std::filesystem::exists("/dev/gpiochip97"));
  expect_fails("/dev/gpiochip97",
               "GPIO chip /dev/gpiochip97 cannot be opened: No such file or directory");
  expect_fails("gpiochip98", "GPIO chip /dev/gpiochip98 cannot be opened: No such file");
  expect_fails("99", "GPIO chip /dev/gpiochip99 cannot be opened");
}

TEST(GpiodChip, SomethingThatIsNotAGpioChipIsRefused) {
  expect_fails("/dev/null", "GPIO chip /dev/null cannot be opened");
  const auto tmp = std::filesystem::temp_directory_path() / "agw-hw-not-a-chip";
  std::ofstream(tmp) << "x";
  expect_fails(tmp.string(), "GPIO chip " + tmp.string() + " cannot be opened");
  std::filesystem::remove(tmp);
}

TEST(GpiodChip, EmptyNameIsAConfigError) {
  auto c = open_gpiod_chip("");
  ASSERT_FALSE(c.has_value());
  EXPECT_EQ(c.error().code, make_error_code(HwErrc::kConfigInvalid));
  EXPECT_FALSE(c.error().message.empty());
}

}  // namespace
}  // namespace agw::gateway::source::hw
