// READ_PARAMETER values.
#include "gateway/commands/parameters.hpp"

#include <numbers>

namespace agw::gateway {

std::expected<float, Result> read_parameter(const calib::Calibration& c, std::uint8_t index,
                                            std::uint64_t store_generation) noexcept {
  constexpr double kMv = 1000.0;
  const auto& e = c.electrical;
  const auto harmonic = [&](unsigned i, auto value) -> float {
    return i < c.harmonics.count && i < calib::kMaxHarmonics ? static_cast<float>(value(i)) : 0.0f;
  };
  const unsigned first_order = static_cast<unsigned>(ParameterIndex::kHarmonicOrder0);
  const unsigned first_cos = static_cast<unsigned>(ParameterIndex::kHarmonicCosDeg0);
  const unsigned first_sin = static_cast<unsigned>(ParameterIndex::kHarmonicSinDeg0);
  if (index >= first_order && index < first_order + kHarmonicParameterCount)
    return harmonic(index - first_order, [&](unsigned i) { return c.harmonics.order[i]; });
  if (index >= first_cos && index < first_cos + kHarmonicParameterCount)
    return harmonic(index - first_cos, [&](unsigned i) { return c.harmonics.cos_coef[i]; });
  if (index >= first_sin && index < first_sin + kHarmonicParameterCount)
    return harmonic(index - first_sin, [&](unsigned i) { return c.harmonics.sin_coef[i]; });

  switch (static_cast<ParameterIndex>(index)) {
    case ParameterIndex::kCalValid:
      return c.calibrated ? 1.0f : 0.0f;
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
      return c.direction < 0 ? static_cast<float>(Direction::kCw)
                             : static_cast<float>(Direction::kCcw);
    case ParameterIndex::kMechanicalKind:
      return static_cast<float>(static_cast<unsigned>(c.mechanical));
    case ParameterIndex::kHarmonicCount:
      return static_cast<float>(c.harmonics.count);
    case ParameterIndex::kTableCount:
      return static_cast<float>(c.table.count);
    case ParameterIndex::kStoreGeneration:
      return static_cast<float>(store_generation);
    default:
      return std::unexpected(Result::kNackBadArgument);
  }
}

}  // namespace agw::gateway
