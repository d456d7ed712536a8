// READ_PARAMETER values.
#include "gateway/commands/parameters.hpp"

#include <algorithm>
#include <limits>
#include <numbers>

namespace agw::gateway::commands {

bool is_integer_parameter(std::uint8_t index) noexcept {
  const unsigned first_order = static_cast<unsigned>(ParameterIndex::kHarmonicOrder0);
  if (index >= first_order && index < first_order + kHarmonicParameterCount) return true;
  switch (static_cast<ParameterIndex>(index)) {
    case ParameterIndex::kCalValid:
    case ParameterIndex::kDirection:
    case ParameterIndex::kMechanicalKind:
    case ParameterIndex::kHarmonicCount:
    case ParameterIndex::kTableCount:
    case ParameterIndex::kStoreGeneration:
    case ParameterIndex::kDbcRevision:
      return true;
    default:
      return false;
  }
}

std::expected<ParameterNumber, Result> read_parameter(const calib::Calibration& c,
                                                      std::uint8_t index,
                                                      std::uint64_t store_generation) noexcept {
  constexpr double kMv = 1000.0;
  const auto& e = c.electrical;
  const auto present = [&](unsigned i) {
    return i < c.harmonics.count && i < calib::kMaxHarmonics;
  };
  const auto harmonic = [&](unsigned i, auto value) -> float {
    return present(i) ? static_cast<float>(value(i)) : 0.0f;
  };
  const unsigned first_order = static_cast<unsigned>(ParameterIndex::kHarmonicOrder0);
  const unsigned first_cos = static_cast<unsigned>(ParameterIndex::kHarmonicCosDeg0);
  const unsigned first_sin = static_cast<unsigned>(ParameterIndex::kHarmonicSinDeg0);
  if (index >= first_order && index < first_order + kHarmonicParameterCount) {
    const unsigned i = index - first_order;
    return present(i) ? static_cast<std::uint32_t>(c.harmonics.order[i]) : std::uint32_t{0};
  }
  if (index >= first_cos && index < first_cos + kHarmonicParameterCount)
    return harmonic(index - first_cos, [&](unsigned i) { return c.harmonics.cos_coef[i]; });
  if (index >= first_sin && index < first_sin + kHarmonicParameterCount)
    return harmonic(index - first_sin, [&](unsigned i) { return c.harmonics.sin_coef[i]; });

  switch (static_cast<ParameterIndex>(index)) {
    case ParameterIndex::kCalValid:
      return c.calibrated ? std::uint32_t{1} : std::uint32_t{0};
    case ParameterIndex::kOffsetSinMv:
      return static_cast<float>(e.offset_sin * kMv);
    case ParameterIndex::kOffsetCosMv:
      return static_cast<float>(e.offset_cos * kMv);
    case ParameterIndex::kAmplitudeSinMv:
      return static_cast<float>(e.amplitude_sin * kMv);
    case ParameterIndex::kAmplitudeCosMv:
      return static_cast<float>(e.amplitude_cos * kMv);
    case ParameterIndex::kBetaDeg:
      return static_cast<float>(e.beta_rad * 180.0 / std::numbers::pi);
    case ParameterIndex::kZeroOffsetDeg:
      return static_cast<float>(c.zero_offset_deg);
    case ParameterIndex::kDirection:
      return static_cast<std::uint32_t>(c.direction < 0 ? Direction::kCw : Direction::kCcw);
    case ParameterIndex::kMechanicalKind:
      return static_cast<std::uint32_t>(c.mechanical);
    case ParameterIndex::kHarmonicCount:
      return static_cast<std::uint32_t>(c.harmonics.count);
    case ParameterIndex::kTableCount:
      return static_cast<std::uint32_t>(c.table.count);
    case ParameterIndex::kStoreGeneration:
      return static_cast<std::uint32_t>(
          std::min<std::uint64_t>(store_generation, std::numeric_limits<std::uint32_t>::max()));
    case ParameterIndex::kDbcRevision:
      return kDbcContractRevision;
    default:
      return std::unexpected(Result::kNackBadArgument);
  }
}

}  // namespace agw::gateway::commands
