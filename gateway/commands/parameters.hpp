// gateway/commands/parameters.hpp — READ_PARAMETER: the value of a DBC ParameterIndex for a
// calibration, in the unit its name gives (mV, deg; enums as their DBC values).
#pragma once

#include <cstdint>
#include <expected>

#include "calib/types.hpp"
#include "gateway/commands/command_types.hpp"

namespace agw::gateway::commands {

/// Whether the parameter travels as an integer (ParameterInteger): CAL_VALID, DIRECTION,
/// MECHANICAL_KIND, HARMONIC_COUNT, TABLE_COUNT, STORE_GENERATION, DBC_REVISION,
/// HARMONIC_ORDER_i. The others are float32 (ParameterValue).
[[nodiscard]] bool is_integer_parameter(std::uint8_t index) noexcept;

/// Unknown index → kNackBadArgument. HARMONIC_*_i past the harmonic count read 0.
/// DIRECTION reads the DBC Direction value (0 CCW, 1 CW); MECHANICAL_KIND 0 none, 1 harmonic,
/// 2 table; CAL_VALID 1/0; STORE_GENERATION saturates at 2^32 − 1; DBC_REVISION is
/// kDbcContractRevision. The alternative of the result is the parameter's kind
/// (is_integer_parameter).
[[nodiscard]] std::expected<ParameterNumber, Result> read_parameter(
    const calib::Calibration& calibration, std::uint8_t index,
    std::uint64_t store_generation) noexcept;

}  // namespace agw::gateway::commands
