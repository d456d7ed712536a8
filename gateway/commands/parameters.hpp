// gateway/commands/parameters.hpp — READ_PARAMETER: the value of a DBC ParameterIndex for a
// calibration, in the unit its name gives (mV, deg; enums as their DBC values).
#pragma once

#include <cstdint>
#include <expected>

#include "calib/types.hpp"
#include "gateway/commands/command_types.hpp"

namespace agw::gateway {

/// Unknown index → kNackBadArgument. HARMONIC_*_i past the harmonic count read 0.
/// DIRECTION reads the DBC Direction value (0 CCW, 1 CW); MECHANICAL_KIND 0 none, 1 harmonic,
/// 2 table; CAL_VALID 1/0; STORE_GENERATION is exact up to 2^24 (float32).
[[nodiscard]] std::expected<float, Result> read_parameter(const calib::Calibration& calibration,
                                                          std::uint8_t index,
                                                          std::uint64_t store_generation) noexcept;

}  // namespace agw::gateway
