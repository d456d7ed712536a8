// READ_PARAMETER values for every index of the DBC table, units as the names say; integer
// parameters as integers (STORE_GENERATION exact beyond 2^24, saturating at 2^32 − 1).
#include "gateway/commands/parameters.hpp"

#include <gtest/gtest.h>

#include <numbers>
#include <variant>

#include "gateway/store/tests/store_test_support.hpp"

namespace agw::gateway::commands {
namespace {

/// A float parameter's value (fails the test for an integer one).
float read(const calib::Calibration& c, unsigned index, std::uint64_t generation = 7) {
  const auto v = read_parameter(c, static_cast<std::uint8_t>(index), generation);
  EXPECT_TRUE(v && std::holds_alternative<float>(*v)) << index;
  EXPECT_FALSE(is_integer_parameter(static_cast<std::uint8_t>(index))) << index;
  return v && std::holds_alternative<float>(*v) ? std::get<float>(*v) : -12345.0f;
}

/// An integer parameter's value (fails the test for a float one).
std::uint32_t integer(const calib::Calibration& c, unsigned index, std::uint64_t generation = 7) {
  const auto v = read_parameter(c, static_cast<std::uint8_t>(index), generation);
  EXPECT_TRUE(v && std::holds_alternative<std::uint32_t>(*v)) << index;
  EXPECT_TRUE(is_integer_parameter(static_cast<std::uint8_t>(index))) << index;
  return v && std::holds_alternative<std::uint32_t>(*v) ? std::get<std::uint32_t>(*v) : 12345u;
}

TEST(ReadParameter, NamedParameters) {
  const calib::Calibration c = test::sample_calibration();
  EXPECT_EQ(integer(c, 0), 1u);
  EXPECT_FLOAT_EQ(read(c, 1), static_cast<float>(c.electrical.offset_sin * 1000));
  EXPECT_FLOAT_EQ(read(c, 2), static_cast<float>(c.electrical.offset_cos * 1000));
  EXPECT_FLOAT_EQ(read(c, 3), static_cast<float>(c.electrical.amplitude_sin * 1000));
  EXPECT_FLOAT_EQ(read(c, 4), static_cast<float>(c.electrical.amplitude_cos * 1000));
  EXPECT_FLOAT_EQ(read(c, 5), 1.5f);  // 0.02617993877991494 rad
  EXPECT_FLOAT_EQ(read(c, 6), static_cast<float>(c.zero_offset_deg));
  EXPECT_EQ(integer(c, 7), 1u);  // direction −1 = CW = 1
  EXPECT_EQ(integer(c, 8), 1u);  // harmonic
  EXPECT_EQ(integer(c, 9), 3u);
  EXPECT_EQ(integer(c, 10), 3u);
  EXPECT_EQ(integer(c, 11, 42), 42u);
  EXPECT_EQ(integer(c, 12), kDbcContractRevision);  // DBC_REVISION
  EXPECT_EQ(integer(calib::Calibration{}, 0), 0u);
  EXPECT_EQ(integer(calib::Calibration{}, 7), 0u);  // +1 = CCW = 0
}

TEST(ReadParameter, StoreGenerationIsExactAndSaturates) {
  const calib::Calibration c = test::sample_calibration();
  EXPECT_EQ(integer(c, 11, (1u << 24) + 1), (1u << 24) + 1);  // float32 would give 2^24
  EXPECT_EQ(integer(c, 11, 4294967295u), 4294967295u);
  EXPECT_EQ(integer(c, 11, 4294967296u), 4294967295u);
  EXPECT_EQ(integer(c, 11, ~std::uint64_t{0}), 4294967295u);
}

TEST(ReadParameter, HarmonicTables) {
  const calib::Calibration c = test::sample_calibration();
  EXPECT_EQ(integer(c, 32), 1u);
  EXPECT_EQ(integer(c, 33), 2u);
  EXPECT_EQ(integer(c, 34), 4u);
  EXPECT_EQ(integer(c, 35), 0u) << "past the count";
  EXPECT_EQ(integer(c, 47), 0u);
  EXPECT_FLOAT_EQ(read(c, 48), 0.3f);
  EXPECT_FLOAT_EQ(read(c, 49), -0.0123456789f);
  EXPECT_FLOAT_EQ(read(c, 64), -0.1f);
  EXPECT_FLOAT_EQ(read(c, 66), 2.5e-7f);
  EXPECT_EQ(read(c, 79), 0.0f);
}

TEST(ReadParameter, EveryUndefinedIndexIsABadArgument) {
  for (unsigned i = 0; i < 256; ++i) {
    const bool defined = i <= 12 || (i >= 32 && i <= 79);
    const auto v = read_parameter(test::sample_calibration(), static_cast<std::uint8_t>(i), 1);
    EXPECT_EQ(v.has_value(), defined) << i;
    if (!defined) {
      EXPECT_EQ(v.error(), Result::kNackBadArgument);
    }
  }
}

}  // namespace
}  // namespace agw::gateway::commands
