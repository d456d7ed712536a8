// READ_PARAMETER values for every index of the DBC table, units as the names say.
#include "gateway/commands/parameters.hpp"

#include <gtest/gtest.h>

#include <numbers>

#include "gateway/store/tests/store_test_support.hpp"

namespace agw::gateway {
namespace {

float read(const calib::Calibration& c, unsigned index, std::uint64_t generation = 7) {
  const auto v = read_parameter(c, static_cast<std::uint8_t>(index), generation);
  EXPECT_TRUE(v) << index;
  return v.value_or(-12345.0f);
}

TEST(ReadParameter, NamedParameters) {
  const calib::Calibration c = test::sample_calibration();
  EXPECT_EQ(read(c, 0), 1.0f);
  EXPECT_FLOAT_EQ(read(c, 1), static_cast<float>(c.electrical.offset_sin * 1000));
  EXPECT_FLOAT_EQ(read(c, 2), static_cast<float>(c.electrical.offset_cos * 1000));
  EXPECT_FLOAT_EQ(read(c, 3), static_cast<float>(c.electrical.amplitude_sin * 1000));
  EXPECT_FLOAT_EQ(read(c, 4), static_cast<float>(c.electrical.amplitude_cos * 1000));
  EXPECT_FLOAT_EQ(read(c, 5), 1.5f);  // 0.02617993877991494 rad
  EXPECT_FLOAT_EQ(read(c, 6), static_cast<float>(c.zero_offset_deg));
  EXPECT_EQ(read(c, 7), 1.0f);  // direction −1 = CW = 1
  EXPECT_EQ(read(c, 8), 1.0f);  // harmonic
  EXPECT_EQ(read(c, 9), 3.0f);
  EXPECT_EQ(read(c, 10), 3.0f);
  EXPECT_EQ(read(c, 11, 42), 42.0f);
  EXPECT_EQ(read(calib::Calibration{}, 0), 0.0f);
  EXPECT_EQ(read(calib::Calibration{}, 7), 0.0f);  // +1 = CCW = 0
}

TEST(ReadParameter, HarmonicTables) {
  const calib::Calibration c = test::sample_calibration();
  EXPECT_EQ(read(c, 32), 1.0f);
  EXPECT_EQ(read(c, 33), 2.0f);
  EXPECT_EQ(read(c, 34), 4.0f);
  EXPECT_EQ(read(c, 35), 0.0f) << "past the count";
  EXPECT_EQ(read(c, 47), 0.0f);
  EXPECT_FLOAT_EQ(read(c, 48), 0.3f);
  EXPECT_FLOAT_EQ(read(c, 49), -0.0123456789f);
  EXPECT_FLOAT_EQ(read(c, 64), -0.1f);
  EXPECT_FLOAT_EQ(read(c, 66), 2.5e-7f);
  EXPECT_EQ(read(c, 79), 0.0f);
}

TEST(ReadParameter, EveryUndefinedIndexIsABadArgument) {
  for (unsigned i = 0; i < 256; ++i) {
    const bool defined = i <= 11 || (i >= 32 && i <= 79);
    const auto v = read_parameter(test::sample_calibration(), static_cast<std::uint8_t>(i), 1);
    EXPECT_EQ(v.has_value(), defined) << i;
    if (!defined) {
      EXPECT_EQ(v.error(), Result::kNackBadArgument);
    }
  }
}

}  // namespace
}  // namespace agw::gateway
